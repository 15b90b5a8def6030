"""ApakContainerAPI: the region the elements pack into.

Container: the one `BasisCurves` prim with `ApakContainerAPI`: linear curves, each closed
(wrap "periodic", or first point == last point), at least 3 distinct points, simple,
non-zero area. The curve of largest area is the outer loop (returned counter-clockwise),
every other curve a hole (returned clockwise) that must lie inside the outer loop without
touching another hole. Points are in scene units; the prim's world transform applies and
must not be animated. `apak:container:mask` is returned resolved to a file path when the
asset exists, as authored if not.

Animated container: time samples on `points` (never on `curveVertexCounts`, so every sample
has the same point count per curve), each at a time code within [startTimeCode, endTimeCode],
mapped to loop time t as element keys are (stage.LoadContext.animation_time); USD's linear
interpolation between samples is the container's between its keys (scene.ContainerKeys). In a
looping scene (apak:option:loop) there must be a sample at the end time code, equal to the
shape at the start (within 1e-6 of the container's size); it is dropped, and the animation
wraps from its last key to its first (USD holds the last sample to the end, so without it a
viewer's loop would jump). A scene that does not loop keeps every sample and holds the end keys.
One sample, or samples all equal, make a static container. The curve of largest area at the
first key is the outer loop throughout. At every key, and halfway between consecutive keys
(where linear interpolation can fold a curve), each curve passes the static checks, the holes
lie inside the outer loop without touching one another, and each curve keeps its orientation;
errors name the time code. Loops are reordered to run as above, the same way at every key;
`Container.outer` and `holes` are the shape at t = 0.

`apak:container:orientationField` is none, radial, tangential or grid; a grid is
`orientationGrid` (float2[], row-major, rows * cols non-zero finite vectors) with
`orientationGridSize` (rows, cols), each at least 2, returned as a (rows, cols, 2) array;
grid values with another field are an error. Elements with orientation "field" need a field.

Mirror (`apak:option:mirror` x or y): the container must be static and, holes included, equal
its reflection about the line through its bounding-box centre (symmetric difference below 1e-6
of its area).
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from ..polygon import signed_area
from ..scene import Container, ContainerKeys, Options
from .attributes import check_magnitude, choice, is_finite, typed_value
from .geometry import apply_transform, read_curves, relative_transform
from .schema import CONTAINER_API
from .stage import LoadContext

# Allowed values of apak:container:orientationField (as the schema's allowedTokens).
ORIENTATION_FIELDS = ("none", "radial", "tangential", "grid")

# A looping container's closing sample may differ from its first by this much of the container's size.
LOOP_TOLERANCE = 1e-6


def read_container(ctx: LoadContext, prims: list[Usd.Prim], options: Options) -> Container:
    """The container from the prims that apply ApakContainerAPI (there must be exactly one)."""
    prim, mask = container_prim(ctx, prims)
    codes, shapes = read_shapes(ctx, prim)
    still = codes is None or all(same_shape(shapes[0], s) for s in shapes[1:])
    if not still and options.loop:
        codes, shapes = close_loop(ctx, prim, codes, shapes)
    keys = None
    if still:
        order = check_shape(ctx, prim, shapes[0], "" if codes is None else f" at time code {codes[0]:g}")
        outer, *holes = oriented(shapes[0], order, flips(shapes[0], order))
    else:
        keys = container_keys(ctx, prim, codes, shapes, periodic=options.loop)
        outer, holes = keys.at(0.0)
    field, grid = read_orientation_field(ctx, prim)
    return Container(
        prim_path=str(prim.GetPath()),
        outer=outer,
        holes=holes,
        mask_asset=mask,
        orientation_field=field,
        orientation_grid=grid,
        keys=keys,
    )


def container_prim(ctx: LoadContext, prims: list[Usd.Prim]) -> tuple[Usd.Prim, str | None]:
    """The one container prim, a BasisCurves, and its mask asset's path (None when unset)."""
    if not prims:
        raise ctx.error(f"no container: apply {CONTAINER_API} to a BasisCurves prim of closed linear curves")
    if len(prims) > 1:
        raise ctx.error(f"more than one container (also {prims[0].GetPath()})", prims[1], "apiSchemas")
    prim = prims[0]
    mask = None
    v = typed_value(ctx, prim, "apak:container:mask")
    if v is not None and getattr(v, "path", ""):
        mask = v.resolvedPath or v.path
    if not prim.IsA(UsdGeom.BasisCurves):
        hint = " (trace the mask into curves first: apak import-svg --container MASK.png)" if mask else ""
        raise ctx.error(
            f"{CONTAINER_API} must be applied to a BasisCurves prim, not a "
            f"'{prim.GetTypeName() or 'typeless'}' prim{hint}",
            prim,
            "apiSchemas",
        )
    return prim, mask


def read_shapes(ctx: LoadContext, prim: Usd.Prim) -> tuple[list[float] | None, list[list[np.ndarray]]]:
    """The container's loops in world space at each sample's time code (codes None: not sampled)."""
    curves = UsdGeom.BasisCurves(prim)
    if curves.GetCurveVertexCountsAttr().GetNumTimeSamples():
        raise ctx.error(
            "must not be animated: a container keeps its point counts (animate its points)", prim, "curveVertexCounts"
        )
    points = curves.GetPointsAttr()
    if ctx.has_range:  # without one, read_curves says time samples need a range
        for code in points.GetTimeSamples():
            if not ctx.start <= code <= ctx.end:
                raise ctx.error(
                    f"has a time sample at time code {code:g}, outside the stage's time range "
                    f"({ctx.start:g} to {ctx.end:g})",
                    prim,
                    "points",
                )
    keys = read_curves(ctx, prim, animated=True)
    codes = ctx.sample_codes(points, prim)
    shapes = [loops for _, loops in keys]
    m = relative_transform(ctx, prim, None, "the container")
    if m is not None:
        shapes = [apply_transform(loops, m) for loops in shapes]
        for k, loops in enumerate(shapes):
            when = " after its transform" + ("" if codes is None else f" at time code {codes[k]:g}")
            for lp in loops:
                check_magnitude(ctx, lp, prim, "xformOpOrder", when)
    return codes, shapes


def same_shape(a: list[np.ndarray], b: list[np.ndarray], atol: float = 0.0) -> bool:
    """Two shapes' loops agree point for point, within atol."""
    return all(np.allclose(p, q, rtol=0.0, atol=atol) for p, q in zip(a, b))


def close_loop(
    ctx: LoadContext, prim: Usd.Prim, codes: list[float], shapes: list[list[np.ndarray]]
) -> tuple[list[float], list[list[np.ndarray]]]:
    """A looping scene's samples without the closing one at the end time code, which must match the start.

    The closing sample is required: USD holds the last sample up to the end time code, so without
    it a viewer's loop would jump back to the start, and the packing, whose loop closes, would
    disagree with the stage. USD holds the first sample before it, so the shape at the start is the
    first sample's. Where that sample comes later, a key at the start with the first sample's shape
    is added (the closing sample's, within tolerance), and the hold up to the first sample stays a hold."""
    if len(codes) < 2:
        return codes, shapes
    if codes[-1] != ctx.end:
        raise ctx.error(
            f"the container's animation must loop: the scene loops (apak:option:loop), so its points "
            f"need a closing sample at the end time code {ctx.end:g} equal to the one at time code "
            f"{ctx.start:g} (the last sample is at {codes[-1]:g})",
            prim,
            "points",
        )
    size = float(np.ptp(np.vstack(shapes[0]), axis=0).max())
    if not same_shape(shapes[-1], shapes[0], LOOP_TOLERANCE * size):
        gap = max(float(np.abs(p - q).max()) for p, q in zip(shapes[-1], shapes[0]))
        raise ctx.error(
            f"the container's animation must loop: points at time code {ctx.end:g} differ from "
            f"time code {ctx.start:g} (by up to {gap:.3g}; the scene loops, apak:option:loop)",
            prim,
            "points",
        )
    if codes[0] == ctx.start:
        return codes[:-1], shapes[:-1]
    return [ctx.start] + codes[:-1], [shapes[0]] + shapes[:-1]


def container_keys(
    ctx: LoadContext, prim: Usd.Prim, codes: list[float], shapes: list[list[np.ndarray]], periodic: bool
) -> ContainerKeys:
    """The keys of an animated container, checked at every key and halfway between keys."""
    order = check_shape(ctx, prim, shapes[0], f" at time code {codes[0]:g}")
    signs = np.sign([signed_area(lp) for lp in shapes[0]])
    for when, loops in checked_times(ctx, codes, shapes, periodic):
        check_shape(ctx, prim, loops, when, order)
        for k, lp in enumerate(loops):
            if np.sign(signed_area(lp)) != signs[k]:
                # signs[k] is the first key's direction; this time runs the other way.
                now, first = ("clockwise", "counter-clockwise")[:: int(signs[k])]
                raise ctx.error(
                    f"curve {k} runs {now}{when}, but {first} at time code {codes[0]:g}: a curve "
                    "must keep its direction",
                    prim,
                    "points",
                )
    flipped = flips(shapes[0], order)
    per_key = [oriented(loops, order, flipped) for loops in shapes]
    return ContainerKeys(
        times=np.array([ctx.animation_time(c) for c in codes], dtype=np.float64),
        outer=np.ascontiguousarray(np.stack([s[0] for s in per_key])),
        holes=[np.ascontiguousarray(np.stack([s[h] for s in per_key])) for h in range(1, len(order))],
        periodic=periodic,
    )


def checked_times(ctx: LoadContext, codes: list[float], shapes: list[list[np.ndarray]], periodic: bool):
    """(when, loops) at every key, then halfway from each key to the next, the wrap to the first key
    included when periodic: two good keys can blend into a folded curve. The keys come first, so that
    a bad key is named itself rather than as the in-between shapes it spoils."""
    count = len(codes)
    for k in range(count):
        yield f" at time code {codes[k]:g}", shapes[k]
    for k in range(count if periodic else count - 1):
        j = (k + 1) % count
        to = codes[j] + (ctx.end - ctx.start if j == 0 else 0.0)
        yield (f" between time codes {codes[k]:g} and {to:g}", [0.5 * (p + q) for p, q in zip(shapes[k], shapes[j])])


def read_orientation_field(ctx: LoadContext, prim: Usd.Prim) -> tuple[str, np.ndarray | None]:
    """apak:container:orientationField and, with "grid", the (rows, cols, 2) grid."""
    fname, gname, sname = (
        "apak:container:orientationField",
        "apak:container:orientationGrid",
        "apak:container:orientationGridSize",
    )
    field = choice(ctx, prim, fname, ORIENTATION_FIELDS)
    raw = typed_value(ctx, prim, gname)
    vec = np.array(raw if raw is not None else [], dtype=np.float64).reshape(-1, 2)
    size = typed_value(ctx, prim, sname)
    rows, cols = (int(v) for v in (size if size is not None else (0, 0)))
    if field != "grid":
        if len(vec) or (rows, cols) != (0, 0):
            which = gname if len(vec) else sname
            raise ctx.error(
                f"is set but orientationField is '{field}'; set orientationField to \"grid\" or remove the grid",
                prim,
                which,
            )
        return str(field), None
    if len(vec) == 0:
        raise ctx.error(
            'orientationField "grid" needs a grid: rows * cols direction vectors (x, y), '
            "with orientationGridSize = (rows, cols)",
            prim,
            gname,
        )
    if (rows, cols) == (0, 0):
        raise ctx.error(f"is unset, but orientationGrid has {len(vec)} vectors; set it to (rows, cols)", prim, sname)
    if rows < 2 or cols < 2:
        raise ctx.error(f"must be at least (2, 2) (rows, cols), got ({rows}, {cols})", prim, sname)
    if rows * cols != len(vec):
        raise ctx.error(
            f"has {len(vec)} vectors, but orientationGridSize ({rows}, {cols}) needs {rows * cols}", prim, gname
        )
    if not is_finite(vec):
        k = int(np.argmax(~np.all(np.isfinite(vec), axis=1)))
        raise ctx.error(f"has NaN or infinite values (vector {k}, row {k // cols}, column {k % cols})", prim, gname)
    norm = np.hypot(vec[:, 0], vec[:, 1])
    if np.any(norm <= 1e-12 * max(float(norm.max()), 1e-300)):
        k = int(np.argmin(norm))
        raise ctx.error(
            f"has a zero vector (vector {k}, row {k // cols}, column {k % cols}); every sample needs a direction",
            prim,
            gname,
        )
    return "grid", vec.reshape(rows, cols, 2)


def check_shape(
    ctx: LoadContext, prim: Usd.Prim, loops: list[np.ndarray], when: str, order: list[int] | None = None
) -> list[int]:
    """The curve indices, outer loop first then the holes by decreasing area, of a valid shape.

    Each curve simple with non-zero area; the holes inside the outer loop, apart from one another.
    `order` (from the first key) fixes which curve is the outer loop; None takes the largest."""
    from shapely.geometry import MultiPoint, Polygon
    from shapely.validation import explain_validity

    scale = max(float(np.ptp(np.vstack(loops), axis=0).max()), 1e-300)
    polys = []
    for k, lp in enumerate(loops):
        # Collinear points (or a zero scale) first: shapely calls those self-intersecting too.
        if MultiPoint(lp).convex_hull.area <= 1e-12 * scale * scale:
            raise ctx.error(f"curve {k} has zero area{when}", prim, "points")
        poly = Polygon(lp)
        if not poly.is_valid:
            raise ctx.error(f"curve {k} is self-intersecting{when} ({explain_validity(poly)})", prim, "points")
        if abs(signed_area(lp)) <= 1e-12 * scale * scale:
            raise ctx.error(f"curve {k} has zero area{when}", prim, "points")
        polys.append(poly)
    if order is None:
        order = sorted(range(len(loops)), key=lambda k: -polys[k].area)
    outer_k = order[0]
    holes: list[int] = []
    for k in order[1:]:
        if not polys[outer_k].contains(polys[k]):
            raise ctx.error(f"hole (curve {k}) is not inside the outer loop (curve {outer_k}){when}", prim, "points")
        for j in holes:
            if polys[k].intersects(polys[j]):
                raise ctx.error(f"holes (curves {j} and {k}) intersect{when}", prim, "points")
        holes.append(k)
    return order


def flips(loops: list[np.ndarray], order: list[int]) -> list[bool]:
    """Which loops, in `order`, must be reversed to run outer counter-clockwise and holes clockwise."""
    return [(signed_area(loops[k]) < 0) == (i == 0) for i, k in enumerate(order)]


def oriented(loops: list[np.ndarray], order: list[int], flipped: list[bool]) -> list[np.ndarray]:
    """The loops in `order`, those `flipped` reversed (the same at every key, so points still correspond)."""
    return [np.ascontiguousarray(loops[k][::-1] if f else loops[k]) for k, f in zip(order, flipped)]


def check_mirror(ctx: LoadContext, container: Container, options: Options, settings_prim: str) -> None:
    """With apak:option:mirror, the container must be static and equal its reflection about the
    chosen line (the solver packs one half and reflects it, which a moving container would not allow)."""
    if options.mirror == "none":
        return
    if container.animated:
        raise ctx.error(
            f"is '{options.mirror}', but the container {container.prim_path} is animated: a mirrored "
            'packing needs a static container (set apak:option:mirror to "none")',
            settings_prim,
            "apak:option:mirror",
        )
    lo, hi = container.outer.min(axis=0), container.outer.max(axis=0)
    centre = (lo + hi) / 2
    diff = mirror_difference(container.outer, container.holes, options.mirror, centre)
    if diff >= 1e-6:
        line = (
            f"the vertical line x = {centre[0]:g}"
            if options.mirror == "x"
            else f"the horizontal line y = {centre[1]:g}"
        )
        raise ctx.error(
            f"is '{options.mirror}', but the container {container.prim_path} is not mirror-"
            f"symmetric about {line} (its reflection differs by {diff:.3g} of its area)",
            settings_prim,
            "apak:option:mirror",
        )


def mirror_difference(outer: np.ndarray, holes: list[np.ndarray], mirror: str, centre: np.ndarray) -> float:
    """How far a shape is from its reflection about the line through `centre`: their symmetric
    difference as a share of its area."""
    from shapely.affinity import scale as _scale
    from shapely.geometry import Polygon

    region = Polygon(outer, holes)
    fx, fy = (-1.0, 1.0) if mirror == "x" else (1.0, -1.0)
    mirrored = _scale(region, xfact=fx, yfact=fy, origin=(float(centre[0]), float(centre[1])))
    return region.symmetric_difference(mirrored).area / region.area
