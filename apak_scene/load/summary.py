"""The text `apak validate` prints about a loaded scene."""

from __future__ import annotations

from dataclasses import fields

from ..scene import Element, Options, Scene
from .schema import snake_to_camel


def counted(k: int, word: str) -> str:
    """`3 holes`, `1 hole`."""
    return f"{k} {word}{'' if k == 1 else 's'}"


def summarize(scene: Scene) -> str:
    """A few lines describing a loaded scene, for `apak validate`."""
    from shapely.geometry import Polygon

    c = scene.container
    area = Polygon(c.outer, c.holes).area
    if c.keys is not None:
        areas = [Polygon(*c.keys.at(t)).area for t in c.keys.times]
        motion = (
            f", animated ({len(c.keys.times)} keys{', looping' if c.keys.periodic else ''}, "
            f"area {min(areas):.6g} to {max(areas):.6g})"
        )
    else:
        motion = ""
    lines = [f"scene {scene.path or '(in memory)'}"]
    lines.append(
        f"  container {c.prim_path}: {len(c.outer)} outline points, {counted(len(c.holes), 'hole')}, "
        f"area {area:.6g}{motion}"
        + (f", traced from {c.mask_asset}" if c.mask_asset else "")
        + (
            f", orientation field {c.orientation_field}"
            + (
                f" ({c.orientation_grid.shape[0]} x {c.orientation_grid.shape[1]} grid)"
                if c.orientation_grid is not None
                else ""
            )
            if c.orientation_field != "none"
            else ""
        )
    )

    def describe(e: Element) -> str:
        n_loops = sum(len(p.rest_loops) for p in e.paths)
        n_pts = sum(len(lp) for p in e.paths for lp in p.rest_loops)
        anim = []
        keys = max(len(p.keys) for p in e.paths)
        if keys > 1:
            anim.append(f"{keys} outline keys")
        for op in ("translate", "rotate", "scale"):
            k = len(getattr(e.transform, op))
            if k > 1:
                anim.append(f"{op} {k} keys")
        return f"{e.name}: {counted(len(e.paths), 'path')}, {counted(n_loops, 'loop')}, {n_pts} points" + (
            f", animated ({', '.join(anim)})" if anim else ", static"
        )

    lines.append(f"  library: {counted(len(scene.library), 'element')}")
    for e in scene.library:
        lines.append(f"    {describe(e)}, weight {e.weight:g}")
    lines.append(f"  guides: {len(scene.guides)}")
    for g in scene.guides:
        loop = ""
        if scene.options.loop:
            loop = f", loops to {g.loop_to or g.name}"
        elif g.loop_to:
            loop = f", loopTo {g.loop_to} (ignored: loop option off)"
        lines.append(f"    {describe(g.element)}, {len(g.targets)} targets{loop}")
    defaults = Options()
    changed = [
        (snake_to_camel(f.name), getattr(scene.options, f.name))
        for f in fields(Options)
        if getattr(scene.options, f.name) != getattr(defaults, f.name)
    ]
    if changed:
        lines.append("  options (non-default): " + ", ".join(f"{k}={v}" for k, v in changed))
    else:
        lines.append("  options: all defaults")
    return "\n".join(lines)
