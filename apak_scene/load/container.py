"""ApakContainerAPI: the region the elements pack into.

Container: the one `BasisCurves` prim with `ApakContainerAPI`: linear curves, each closed
(wrap "periodic", or first point == last point), at least 3 distinct points, simple,
non-zero area. The curve of largest area is the outer loop (returned counter-clockwise),
every other curve a hole (returned clockwise) that must lie inside the outer loop without
touching another hole. Points are in scene units; the prim's world transform applies and
must not be animated; nor may the curves. `apak:container:mask` is returned resolved to a
file path when the asset exists, as authored if not.

`apak:container:orientationField` is none, radial, tangential or grid; a grid is
`orientationGrid` (float2[], row-major, rows * cols non-zero finite vectors) with
`orientationGridSize` (rows, cols), each at least 2, returned as a (rows, cols, 2) array;
grid values with another field are an error. Elements with orientation "field" need a field.

Mirror (`apak:option:mirror` x or y): the container, holes included, must equal its
reflection about the line through its bounding-box centre (symmetric difference below 1e-6
of its area).
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from ..polygon import signed_area
from ..scene import Container, Options
from .attributes import check_magnitude, choice, is_finite, typed_value
from .geometry import apply_transform, read_curves, relative_transform
from .schema import CONTAINER_API
from .stage import LoadContext

# Allowed values of apak:container:orientationField (as the schema's allowedTokens).
ORIENTATION_FIELDS = ("none", "radial", "tangential", "grid")


def read_container(ctx: LoadContext, prims: list[Usd.Prim]) -> Container:
    """The container from the prims that apply ApakContainerAPI (there must be exactly one)."""
    from shapely.geometry import MultiPoint, Polygon
    from shapely.validation import explain_validity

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
        hint = (" (trace the mask into curves first: apak import-svg --container MASK.png)"
                if mask else "")
        raise ctx.error(f"{CONTAINER_API} must be applied to a BasisCurves prim, not a "
                        f"'{prim.GetTypeName() or 'typeless'}' prim{hint}", prim, "apiSchemas")
    (_, loops), = read_curves(ctx, prim, animated=False)
    m = relative_transform(ctx, prim, None, "the container")
    if m is not None:
        loops = apply_transform(loops, m)
        for lp in loops:
            check_magnitude(ctx, lp, prim, "xformOpOrder", " after its transform")
    scale = max(float(np.ptp(np.vstack(loops), axis=0).max()), 1e-300)
    polys = []
    for k, lp in enumerate(loops):
        # Collinear points (or a zero scale) first: shapely calls those self-intersecting too.
        if MultiPoint(lp).convex_hull.area <= 1e-12 * scale * scale:
            raise ctx.error(f"curve {k} has zero area", prim, "points")
        poly = Polygon(lp)
        if not poly.is_valid:
            raise ctx.error(f"curve {k} is self-intersecting ({explain_validity(poly)})", prim, "points")
        if abs(signed_area(lp)) <= 1e-12 * scale * scale:
            raise ctx.error(f"curve {k} has zero area", prim, "points")
        polys.append(poly)
    order = sorted(range(len(loops)), key=lambda k: -polys[k].area)
    outer_k = order[0]
    outer = polys[outer_k]
    holes = []
    for k in order[1:]:
        if not outer.contains(polys[k]):
            raise ctx.error(f"hole (curve {k}) is not inside the outer loop (curve {outer_k})", prim, "points")
        for j in holes:
            if polys[k].intersects(polys[j]):
                raise ctx.error(f"holes (curves {j} and {k}) intersect", prim, "points")
        holes.append(k)
    out = loops[outer_k]
    if signed_area(out) < 0:
        out = out[::-1]
    hole_loops = []
    for k in holes:
        h = loops[k]
        if signed_area(h) > 0:
            h = h[::-1]
        hole_loops.append(np.ascontiguousarray(h))
    field, grid = read_orientation_field(ctx, prim)
    return Container(prim_path=str(prim.GetPath()), outer=np.ascontiguousarray(out), holes=hole_loops,
                     mask_asset=mask, orientation_field=field, orientation_grid=grid)


def read_orientation_field(ctx: LoadContext, prim: Usd.Prim) -> tuple[str, np.ndarray | None]:
    """apak:container:orientationField and, with "grid", the (rows, cols, 2) grid."""
    fname, gname, sname = ("apak:container:orientationField", "apak:container:orientationGrid",
                           "apak:container:orientationGridSize")
    field = choice(ctx, prim, fname, ORIENTATION_FIELDS)
    raw = typed_value(ctx, prim, gname)
    vec = np.array(raw if raw is not None else [], dtype=np.float64).reshape(-1, 2)
    size = typed_value(ctx, prim, sname)
    rows, cols = (int(v) for v in (size if size is not None else (0, 0)))
    if field != "grid":
        if len(vec) or (rows, cols) != (0, 0):
            which = gname if len(vec) else sname
            raise ctx.error(f"is set but orientationField is '{field}'; set orientationField to \"grid\" "
                            "or remove the grid", prim, which)
        return str(field), None
    if len(vec) == 0:
        raise ctx.error("orientationField \"grid\" needs a grid: rows * cols direction vectors (x, y), "
                        "with orientationGridSize = (rows, cols)", prim, gname)
    if (rows, cols) == (0, 0):
        raise ctx.error(f"is unset, but orientationGrid has {len(vec)} vectors; set it to (rows, cols)",
                        prim, sname)
    if rows < 2 or cols < 2:
        raise ctx.error(f"must be at least (2, 2) (rows, cols), got ({rows}, {cols})", prim, sname)
    if rows * cols != len(vec):
        raise ctx.error(f"has {len(vec)} vectors, but orientationGridSize ({rows}, {cols}) needs "
                        f"{rows * cols}", prim, gname)
    if not is_finite(vec):
        k = int(np.argmax(~np.all(np.isfinite(vec), axis=1)))
        raise ctx.error(f"has NaN or infinite values (vector {k}, row {k // cols}, column {k % cols})",
                        prim, gname)
    norm = np.hypot(vec[:, 0], vec[:, 1])
    if np.any(norm <= 1e-12 * max(float(norm.max()), 1e-300)):
        k = int(np.argmin(norm))
        raise ctx.error(f"has a zero vector (vector {k}, row {k // cols}, column {k % cols}); every sample "
                        "needs a direction", prim, gname)
    return "grid", vec.reshape(rows, cols, 2)


def check_mirror(ctx: LoadContext, container: Container, options: Options, settings_prim: str) -> None:
    """With apak:option:mirror, the container must equal its reflection about the chosen line."""
    if options.mirror == "none":
        return
    from shapely.affinity import scale as _scale
    from shapely.geometry import Polygon

    region = Polygon(container.outer, container.holes)
    lo, hi = container.outer.min(axis=0), container.outer.max(axis=0)
    centre = (lo + hi) / 2
    fx, fy = (-1.0, 1.0) if options.mirror == "x" else (1.0, -1.0)
    mirrored = _scale(region, xfact=fx, yfact=fy, origin=(float(centre[0]), float(centre[1])))
    diff = region.symmetric_difference(mirrored).area
    if diff >= 1e-6 * region.area:
        line = (f"the vertical line x = {centre[0]:g}" if options.mirror == "x"
                else f"the horizontal line y = {centre[1]:g}")
        raise ctx.error(f"is '{options.mirror}', but the container {container.prim_path} is not mirror-"
                        f"symmetric about {line} (its reflection differs by {diff / region.area:.3g} of its "
                        "area)", settings_prim, "apak:option:mirror")
