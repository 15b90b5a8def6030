"""Memory estimates, checked before anything large is allocated.

A scene whose slice or frame counts would need more memory than the machine has is refused
with the estimate, instead of failing minutes later or being killed by the kernel.
"""

from __future__ import annotations

import os

from apak_scene.scene import Scene

# Per simulated vertex: positions, velocities, reference, forces and gaps on the device
# (about 80 B), its share of the spring and triangle adjacency (about 200 B), and the host
# copies made while building the model and the packing (about 3x the device arrays).
BYTES_PER_VERTEX = 1200
# Per element and frame: replayed paths, silhouette and fill points held for the exporters
# and the USD writer (a few hundred points of 16-24 B, counted twice).
BYTES_PER_ELEMENT_FRAME = 24_000


class BudgetError(Exception):
    """The scene would need more memory than this machine has."""


def physical_memory_bytes() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 16 << 30


def estimate_bytes(scene: Scene, instances: int) -> int:
    o = scene.options
    vertices_per_slice = 2 * max(o.boundary_samples, 3) + int(1.0 / max(o.interior_spacing, 1e-3) ** 2)
    vertices = instances * o.slices * vertices_per_slice
    return vertices * BYTES_PER_VERTEX + instances * o.frames * BYTES_PER_ELEMENT_FRAME


def check_budget(scene: Scene, instances: int, available: int | None = None) -> None:
    need = estimate_bytes(scene, instances)
    have = physical_memory_bytes() if available is None else available
    if need > 0.8 * have:
        o = scene.options
        raise BudgetError(
            f"{scene.path or 'scene'}: {instances} elements x {o.slices} slices and {o.frames} frames would need "
            f"about {need / 2**30:.1f} GiB, more than this machine's {have / 2**30:.1f} GiB: "
            "lower apak:option:slices, apak:option:frames or the element count"
        )
