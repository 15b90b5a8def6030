"""The container as the exporters draw and measure it: one shape, or a shape that changes over the loop.

Every exporter takes a `ContainerShape`. An animated container is an `AnimatedContainerShape`, a
`ContainerShape` whose `outer` and `holes` are its shape at t = 0 (what a writer that knows nothing
of the animation draws) and whose `keys` give its shape at any time. Its `bounds` cover every key,
so a view fitted to it (image size, viewBox, camera) holds still over the animation while the
container moves inside it. `shape_at(container, t)` is the shape to draw or measure a frame of
time t against, for either kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apak_scene.scene import ContainerKeys
from solver.result.frames import ContainerShape, container_shape
from solver.result.packing import Packing


@dataclass
class AnimatedContainerShape(ContainerShape):
    """A container that changes over the loop (`ContainerKeys`, linear between its keys)."""

    keys: ContainerKeys

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # A point moves on straight lines between its keys, so the keys' box holds every time's.
        outer = np.asarray(self.keys.outer, dtype=np.float64).reshape(-1, 2)
        return outer.min(axis=0), outer.max(axis=0)

    def at(self, t: float) -> ContainerShape:
        outer, holes = self.keys.at(t)
        return ContainerShape(outer=outer, holes=list(holes))


def animated_container(keys: ContainerKeys) -> AnimatedContainerShape:
    """The container of `keys`, its `outer` and `holes` the shape at t = 0."""
    outer, holes = keys.at(0.0)
    return AnimatedContainerShape(outer=outer, holes=list(holes), keys=keys)


def packing_container(packing: Packing) -> ContainerShape:
    """The packing's container as the exporters take it: animated when the packing's is."""
    if packing.container_keys is None:
        return container_shape(packing)
    return animated_container(packing.container_keys)


def is_animated(container: ContainerShape) -> bool:
    return isinstance(container, AnimatedContainerShape)


def shape_at(container: ContainerShape, t: float) -> ContainerShape:
    """The container's shape at loop time t: itself when it is static."""
    return container.at(t) if isinstance(container, AnimatedContainerShape) else container
