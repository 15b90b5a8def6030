"""ApakElementAPI: an element's artwork (vector paths, keyframed outlines) and its transform keys.

Elements: prims with `ApakElementAPI`. Without `ApakGuideAPI` they form the library; with
it they are guided instances. An element's name is its prim name, unique across the scene.
Its artwork is its descendant `BasisCurves` prims (the element prim itself included if it
is one) in prim order = paint order: each one `VectorPath`, one curve per subpath, even-odd
fill, colour from `primvars:displayColor` (grey when unset; a colour array). Points are in
the element prim's local space: its ancestors' transforms are ignored, static transforms of
prims between the element and a curve apply. Elements must not nest.

Keyframed outlines: time samples on a curve's `points` (every key the same
`curveVertexCounts`). Transform animation: time samples on the element prim's own xformOps,
in the order translate, rotate, scale: `xformOp:translate` (x, y), `xformOp:rotateZ`
degrees (or the z of `xformOp:rotateXYZ`, whose x and y must be 0), `xformOp:scale` (x, y).
A `xformOp:translate:pivot` pair is accepted and ignored: the transform is always about the
element's rest centroid (scene.TransformKeys). An op or attribute with no time samples
gives one key at t = 0.
On a guide whose `apak:guide:targets` is unset, the translate keys are its path instead
(guide.py takes them out of the element's transform).
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom

from ..polygon import signed_area
from ..scene import Element, PathKey, TransformKeys, VectorPath
from .attributes import authored_specs, check_magnitude, check_type, choice, flag, is_finite, number
from .geometry import apply_transform, check_xform_ops, read_curves, relative_transform
from .schema import CONTAINER_API
from .stage import LoadContext

# Allowed values of apak:element:orientation (as the schema's allowedTokens).
ELEMENT_ORIENTATIONS = ("random", "preferred", "field")

DEFAULT_COLOR = (0.5, 0.5, 0.5)
# Authored type names accepted for primvars:displayColor (the schema's own first); a single colour is read too.
COLOR_TYPES = (
    "color3f[]",
    "color3d[]",
    "color3h[]",
    "float3[]",
    "double3[]",
    "half3[]",
    "color3f",
    "color3d",
    "float3",
    "double3",
)

# The order an element's xformOps must come in.
OP_ORDER = ("translate", "rotate", "scale")


def check_element_prims(ctx: LoadContext, elements: list[Usd.Prim]) -> None:
    """Elements do not nest, and their names are unique."""
    element_paths = {p.GetPath() for p in elements}
    for p in elements:
        a = p.GetParent()
        while a and not a.IsPseudoRoot():
            if a.GetPath() in element_paths:
                raise ctx.error(f"element inside element {a.GetPath()}; elements must not nest", p, "apiSchemas")
            a = a.GetParent()
    names: dict[str, str] = {}
    for p in elements:
        if p.GetName() in names:
            raise ctx.error(
                f"duplicate element name '{p.GetName()}' (also {names[p.GetName()]}); element names must be unique",
                p,
            )
        names[p.GetName()] = str(p.GetPath())


def read_element(ctx: LoadContext, prim: Usd.Prim) -> Element:
    offset = number(ctx, prim, "apak:element:offset", float, lo=0.0)
    weight = number(ctx, prim, "apak:element:weight", float, lo=0.0)
    orientation = choice(ctx, prim, "apak:element:orientation", ELEMENT_ORIENTATIONS)
    angle = number(ctx, prim, "apak:element:preferredAngle", float)
    torsion = flag(ctx, prim, "apak:element:torsion")
    secondary = flag(ctx, prim, "apak:element:secondary")
    paths = []
    for p in Usd.PrimRange(prim, Usd.TraverseInstanceProxies()):
        if p != prim and p.HasAPI(CONTAINER_API):
            raise ctx.error("the container must not be part of an element's artwork", p, "apiSchemas")
        if p.IsA(UsdGeom.BasisCurves):
            paths.append(read_path(ctx, p, prim))
    if not paths:
        raise ctx.error("element has no artwork: add BasisCurves prims (closed linear curves) under it", prim)
    return Element(
        name=prim.GetName(),
        prim_path=str(prim.GetPath()),
        paths=paths,
        transform=read_transform(ctx, prim),
        offset=offset,
        weight=weight,
        orientation=str(orientation),
        preferred_angle=angle,
        torsion=bool(torsion),
        secondary=bool(secondary),
    )


def read_path(ctx: LoadContext, p: Usd.Prim, element: Usd.Prim) -> VectorPath:
    """One BasisCurves prim `p` of an element's artwork, in the element prim's space."""
    keys = read_curves(ctx, p, animated=True)
    m = relative_transform(ctx, p, element, "artwork inside an element") if p != element else None
    if m is not None:
        keys = [(t, apply_transform(loops, m)) for t, loops in keys]
        for _, loops in keys:
            for lp in loops:
                check_magnitude(ctx, lp, p, "xformOpOrder", " after the transforms below the element")
    for t, loops in keys:
        scale = max(float(np.ptp(np.vstack(loops), axis=0).max()), 1e-300)
        for k, lp in enumerate(loops):
            if abs(signed_area(lp)) <= 1e-12 * scale * scale:
                when = "" if len(keys) == 1 else f" at t = {t:g}"
                raise ctx.error(f"curve {k} has zero area{when}", p, "points")
    return VectorPath(
        name=p.GetName(),
        prim_path=str(p.GetPath()),
        color=read_color(ctx, p),
        keys=[PathKey(t=float(t), loops=loops) for t, loops in keys],
    )


def read_color(ctx: LoadContext, prim: Usd.Prim) -> np.ndarray:
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar("displayColor")
    if not pv or not pv.HasValue():
        return np.array(DEFAULT_COLOR, dtype=np.float64)
    check_type(ctx, prim, "primvars:displayColor", COLOR_TYPES)
    v = pv.Get()
    if v is None or len(v) == 0:
        return np.array(DEFAULT_COLOR, dtype=np.float64)
    specs = authored_specs(prim, "primvars:displayColor")
    scalar = bool(specs) and not str(specs[0].typeName).endswith("[]")  # a single colour3f is read too
    c = np.array(v if scalar else v[0], dtype=np.float64).reshape(3)
    if not is_finite(c):
        raise ctx.error("has a NaN or infinite colour", prim, "primvars:displayColor")
    return c


def read_transform(ctx: LoadContext, prim: Usd.Prim) -> TransformKeys:
    """The element prim's own xformOps as translate, rotate and scale keys."""
    x = UsdGeom.Xformable(prim)
    if not x:
        return TransformKeys()
    check_xform_ops(ctx, prim)
    found: dict[str, np.ndarray] = {}
    order = []
    for op in x.GetOrderedXformOps():
        role = op_role(ctx, prim, op)
        if role is None:
            continue
        if role in found:
            raise ctx.error(f"more than one {role} xformOp", prim, op.GetOpName())
        found[role] = read_op_keys(ctx, prim, op, role)
        order.append(role)
    if [OP_ORDER.index(r) for r in order] != sorted(OP_ORDER.index(r) for r in order):
        raise ctx.error(
            f"xformOps in order {order}; an element's ops must come as translate, rotate, scale", prim, "xformOpOrder"
        )
    tk = TransformKeys()
    for role, arr in found.items():
        setattr(tk, role, arr)
    return tk


def op_role(ctx: LoadContext, prim: Usd.Prim, op: UsdGeom.XformOp) -> str | None:
    """translate, rotate or scale: what an element's xformOp animates; None for a pivot, which is ignored."""
    name = op.GetOpName()
    kind = op.GetOpType()
    suffix = op.SplitName()[2:] if len(op.SplitName()) > 2 else []
    T = UsdGeom.XformOp
    if kind == T.TypeTranslate and suffix == ["pivot"]:
        return None  # the transform is always about the rest centroid
    if suffix:
        raise ctx.error(
            f"unsupported xformOp '{name}': use xformOp:translate, xformOp:rotateZ and xformOp:scale", prim, name
        )
    if op.IsInverseOp():
        raise ctx.error(f"unsupported inverse xformOp '{name}'", prim, "xformOpOrder")
    if kind == T.TypeTranslate:
        return "translate"
    if kind in (T.TypeRotateZ, T.TypeRotateXYZ):
        return "rotate"
    if kind == T.TypeScale:
        return "scale"
    raise ctx.error(
        f"unsupported xformOp '{name}': an element's animation is 2D; use "
        "xformOp:translate, xformOp:rotateZ and xformOp:scale",
        prim,
        name,
    )


def read_op_keys(ctx: LoadContext, prim: Usd.Prim, op: UsdGeom.XformOp, role: str) -> np.ndarray:
    """An xformOp's keys: rows (t, degrees) for rotate, (t, x, y) for translate and scale."""
    name = op.GetOpName()
    codes = ctx.sample_codes(op.GetAttr(), prim)
    samples = [(0.0, op.Get())] if codes is None else [(ctx.animation_time(c), op.Get(c)) for c in codes]
    rows = []
    for t, v in samples:
        if v is None:
            continue
        if role == "rotate":
            if op.GetOpType() == UsdGeom.XformOp.TypeRotateXYZ:
                v3 = np.array(v, dtype=np.float64)
                if not is_finite(v3):
                    raise ctx.error("has NaN or infinite values", prim, name)
                if abs(v3[0]) > 1e-9 or abs(v3[1]) > 1e-9:
                    raise ctx.error("rotates about x or y; an element rotates about z only", prim, name)
                v = v3[2]
            rows.append([t, float(v)])
        else:
            v3 = np.array(v, dtype=np.float64).reshape(3)
            rows.append([t, v3[0], v3[1]])
    arr = np.array(rows, dtype=np.float64).reshape(-1, 2 if role == "rotate" else 3)
    if not is_finite(arr):
        raise ctx.error("has NaN or infinite values", prim, name)
    check_magnitude(ctx, arr[:, 1:], prim, name)
    return arr
