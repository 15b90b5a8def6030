"""UsdGeom reads shared by the container and the elements: curve loops and static transforms.

Geometry attributes must have their UsdGeom types (`points` point3f[] or another 3-vector
array, `curveVertexCounts` int[], xformOps their vector or scalar types) and every op named
in `xformOpOrder` must be authored.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from .attributes import authored_specs, check_magnitude, check_type, is_finite
from .stage import LoadContext

# Authored type names accepted for the UsdGeom attributes the loader reads (the schema's own first).
POINTS_TYPES = ("point3f[]", "point3d[]", "point3h[]", "float3[]", "double3[]", "half3[]", "vector3f[]", "vector3d[]")
COUNTS_TYPES = ("int[]", "int64[]")
TOKEN_TYPES = ("token", "string")
SCALAR_OP_TYPES = ("double", "float", "half")
VEC3_OP_TYPES = ("double3", "float3", "half3")


def check_xform_ops(ctx: LoadContext, prim: Usd.Prim) -> None:
    """xformOpOrder names only authored ops of the right value types (USD would warn and skip them)."""
    if not prim.HasAttribute("xformOpOrder"):
        return
    check_type(ctx, prim, "xformOpOrder", ("token[]",))
    order = prim.GetAttribute("xformOpOrder").Get() or []
    for entry in order:
        entry = str(entry)
        if entry == "!resetXformStack!":
            continue
        name = entry[len("!invert!") :] if entry.startswith("!invert!") else entry
        if not prim.HasAttribute(name) or not authored_specs(prim, name):
            raise ctx.error(f"names {name}, which is not authored on the prim", prim, "xformOpOrder")
        parts = name.split(":")
        kind = parts[1] if len(parts) > 1 else ""
        if kind in ("translate", "scale") or (kind.startswith("rotate") and len(kind) == 9):
            allowed = VEC3_OP_TYPES  # translate, scale, rotateXYZ and the other three-axis orders
        elif kind in ("rotateX", "rotateY", "rotateZ"):
            allowed = SCALAR_OP_TYPES
        elif kind == "transform":
            allowed = ("matrix4d",)
        elif kind == "orient":
            allowed = ("quatd", "quatf", "quath")
        else:
            raise ctx.error(f"names {name}, which is not an xformOp", prim, "xformOpOrder")
        check_type(ctx, prim, name, allowed)


def read_curves(ctx: LoadContext, prim: Usd.Prim, *, animated: bool, min_points: int = 3):
    """A BasisCurves prim's loops: a list of (t, [loops]) keys; one key when static.

    Loops are (N, 2) float64, the closing duplicate point removed."""
    curves = UsdGeom.BasisCurves(prim)
    check_type(ctx, prim, "type", TOKEN_TYPES)
    check_type(ctx, prim, "wrap", TOKEN_TYPES)
    check_type(ctx, prim, "curveVertexCounts", COUNTS_TYPES)
    check_type(ctx, prim, "points", POINTS_TYPES)
    ctype = curves.GetTypeAttr().Get() or "cubic"
    if ctype != "linear":
        raise ctx.error(f"curves must be linear, got type {ctype!r}", prim, "type")
    wrap = curves.GetWrapAttr().Get() or "nonperiodic"
    counts_attr = curves.GetCurveVertexCountsAttr()
    points_attr = curves.GetPointsAttr()
    codes = ctx.sample_codes(counts_attr, prim)
    if codes is not None:
        first = list(counts_attr.Get(codes[0]) or [])
        for c in codes:
            if list(counts_attr.Get(c) or []) != first:
                raise ctx.error(
                    "keyframes with differing point counts: curveVertexCounts changes over time; every key "
                    "must have the same loops with the same point counts",
                    prim,
                    "curveVertexCounts",
                )
    counts = [int(c) for c in (counts_attr.Get(codes[0]) if codes else counts_attr.Get()) or []]
    if not counts:
        raise ctx.error("has no curves (curveVertexCounts is empty)", prim, "curveVertexCounts")
    codes = ctx.sample_codes(points_attr, prim)
    if codes is not None and not animated:
        raise ctx.error("must not be animated (points are time-sampled)", prim, "points")
    if codes is None:
        raw = [(0.0, points_attr.Get(), None)]
    else:
        raw = [(ctx.animation_time(c), points_attr.Get(c), c) for c in codes]
    keys = []
    for t, pts, code in raw:
        when = "" if code is None else f" at time code {code:g}"
        if pts is None:
            raise ctx.error("has no points", prim, "points")
        a = np.array(pts, dtype=np.float64).reshape(-1, 3)[:, :2]
        if len(a) != sum(counts):
            msg = f"has {len(a)} points{when}, but curveVertexCounts adds up to {sum(counts)}"
            if code is not None:
                msg = "keyframes with differing point counts: " + msg
            raise ctx.error(msg, prim, "points")
        if not is_finite(a):
            raise ctx.error(f"has NaN or infinite coordinates{when}", prim, "points")
        check_magnitude(ctx, a, prim, "points", when)
        keys.append((t, split_loops(ctx, prim, a, counts, wrap, when, min_points)))
    return keys


def split_loops(
    ctx: LoadContext, prim: Usd.Prim, a: np.ndarray, counts: list[int], wrap: str, when: str, min_points: int
) -> list[np.ndarray]:
    """The closed loops of one key's points `a`, one per curve of `counts` vertices."""
    loops, i = [], 0
    scale = float(np.ptp(a, axis=0).max()) if len(a) else 0.0
    for k, n in enumerate(counts):
        if n < 0:
            raise ctx.error(f"curve {k} has a negative vertex count", prim, "curveVertexCounts")
        loop = a[i : i + n]
        i += n
        if wrap != "periodic":
            if n < 2 or not np.allclose(loop[0], loop[-1], rtol=0, atol=1e-9 * max(scale, 1.0)):
                raise ctx.error(
                    f'curve {k} is open{when}: set wrap = "periodic" or repeat the first point at the end',
                    prim,
                    "wrap",
                )
            loop = loop[:-1]
        if len(loop) < min_points:
            raise ctx.error(
                f"curve {k} has {len(loop)} distinct points; a closed outline needs at least {min_points}",
                prim,
                "points",
            )
        loops.append(loop.copy())
    return loops


def relative_transform(ctx: LoadContext, prim: Usd.Prim, top: Usd.Prim | None, what: str) -> np.ndarray | None:
    """The static 2D affine map (3x2, row-vector convention) from prim's space to top's space.

    top None means world space. None is returned for the identity."""
    chain = []
    p = prim
    while p and not p.IsPseudoRoot() and (top is None or p.GetPath() != top.GetPath()):
        chain.append(p)
        p = p.GetParent()
    m = None
    for p in chain:
        x = UsdGeom.Xformable(p)
        if not x:
            continue
        check_xform_ops(ctx, p)
        if x.TransformMightBeTimeVarying():
            raise ctx.error(
                f"{what} must not be animated by xformOps; animate the element prim or the points", p, "xformOpOrder"
            )
        local = x.GetLocalTransformation(Usd.TimeCode.Default())
        local = np.array(local, dtype=np.float64)
        if not is_finite(local):
            raise ctx.error("has a NaN or infinite transform", p, "xformOpOrder")
        with np.errstate(all="ignore"):  # an overflow shows as a non-finite product, reported below
            m = local if m is None else m @ local
        if x.GetResetXformStack():
            break
    if m is None:
        return None
    if not is_finite(m):
        raise ctx.error("has a NaN or infinite transform", prim, "xformOpOrder")
    if np.allclose(m, np.eye(4)):
        return None
    return np.array([m[0, :2], m[1, :2], m[3, :2]])


def apply_transform(loops: list[np.ndarray], m: np.ndarray) -> list[np.ndarray]:
    """Loops mapped by a 3x2 affine map from `relative_transform` (an overflow checked by the caller)."""
    with np.errstate(all="ignore"):
        return [lp @ m[:2] + m[2] for lp in loops]
