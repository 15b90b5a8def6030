"""Small in-memory scenes for solver and exporter tests, built from plain dataclasses."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from apak_scene.scene import Container, Element, Guide, Options, PathKey, Scene, TransformKeys, VectorPath


def circle(radius: float, n: int = 48, centre=(0.0, 0.0)) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)


def star(points: int = 5, outer: float = 1.0, inner: float = 0.5) -> np.ndarray:
    a = np.arange(2 * points) * np.pi / points + np.pi / 2
    r = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def element(name: str, loop: np.ndarray, color=(0.8, 0.3, 0.2), **kw) -> Element:
    path = VectorPath(
        name="body", prim_path=f"/Scene/Library/{name}/body", color=np.array(color), keys=[PathKey(t=0.0, loops=[loop])]
    )
    return Element(name=name, prim_path=f"/Scene/Library/{name}", paths=[path], **kw)


def rotating_star(name: str, degrees: float) -> Element:
    transform = TransformKeys(rotate=np.array([[0.0, 0.0], [1.0, degrees]]))
    return element(name, star(), color=(0.9, 0.8, 0.1), transform=transform)


def small_scene(count: int = 6, slices: int = 16, guided: bool = True, **options) -> Scene:
    """A disc with `count` unguided discs and stars, plus two guided discs that swap places (a permutation loop)."""
    container = Container(prim_path="/Scene/Container", outer=circle(10.0, 64))
    library = [element("disc", circle(1.0, 24)), rotating_star("star", 72.0)]
    guides = []
    if guided:
        a = np.array([[-5.0, 0.0, 0.0], [0.0, 5.0, 0.5], [5.0, 0.0, 1.0]])
        b = np.array([[5.0, 0.0, 0.0], [0.0, -5.0, 0.5], [-5.0, 0.0, 1.0]])
        guides = [
            Guide(element=element("guide_a", circle(1.0, 24), color=(0.1, 0.3, 0.9)), targets=a, loop_to="guide_b"),
            Guide(element=element("guide_b", circle(1.0, 24), color=(0.1, 0.3, 0.9)), targets=b, loop_to="guide_a"),
        ]
        for g in guides:
            g.element.prim_path = f"/Scene/Guides/{g.name}"
    # Growth coupled along each tube rarely closes every gap at once: a stall window ends the pack once
    # growth is down to 1 % per 200 iterations (a test-sized tail).
    base = Options(
        slices=slices,
        frames=24,
        element_count=count,
        growth_rate=0.2,
        max_iterations=3000,
        stall_window=200,
        stall_growth=0.01,
    )
    return Scene(path="", container=container, library=library, guides=guides, options=replace(base, **options))
