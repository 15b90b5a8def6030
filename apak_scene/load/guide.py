"""ApakGuideAPI: guided elements' targets, and the loops between guides.

`ApakGuideAPI` without `ApakElementAPI` is an error. Guides: `apak:guide:targets` (x, y, t)
in scene units, at least two, t strictly increasing from 0 to 1, every (x, y) inside the
container; scales and orientations empty or one per target.

A guide's path can be keyed the DCC way instead, so that it plays in a timeline: with
`apak:guide:targets` unset (or empty), time samples on the guide prim's own `xformOp:translate`
are its targets, each sample at time code c a target (x, y, t) with t = (c - start) / (end - start)
of the stage's time range (samples beyond the range clamped, as for every animation; ancestors'
transforms ignored, as for an element's). They are then its path and no longer a translate
animation of its element, so the artwork should lie around the prim's origin for the app to show it
where it packs. Targets authored and the translate keyed both is an error: neither can silently win.

Loops (`apak:guide:loopTo`): at most one target, a guided element; no two guides loop to
the same partner. With `apak:option:loop` on, a guide without loopTo loops to itself
(Guide.loop_to = None) -- unless any guide sets loopTo, in which case every guide must set
it (to itself to loop alone), so the loops form a one-to-one permutation. With the loop
option off loopTo is checked the same way but has no effect.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from ..scene import Container, Element, Guide, Options
from .attributes import authored_specs, is_finite, typed_value
from .element import read_element
from .schema import ELEMENT_API, GUIDE_API
from .stage import LoadContext

TARGETS = "apak:guide:targets"
TRANSLATE = "xformOp:translate"


def check_guide_prims(ctx: LoadContext, prims: list[Usd.Prim]) -> None:
    """A guide is an element too: ApakGuideAPI only beside ApakElementAPI."""
    for p in prims:
        if p.HasAPI(GUIDE_API) and not p.HasAPI(ELEMENT_API):
            raise ctx.error(f"{GUIDE_API} needs {ELEMENT_API} on the same prim", p, "apiSchemas")


def read_guide(ctx: LoadContext, prim: Usd.Prim, container: Container) -> Guide:
    element, targets = read_path(ctx, prim, read_element(ctx, prim), container)
    scales = per_target(ctx, prim, "apak:guide:scales", len(targets))
    if scales is not None and np.any(scales <= 0):
        raise ctx.error("scales must be > 0", prim, "apak:guide:scales")
    orientations = per_target(ctx, prim, "apak:guide:orientations", len(targets))
    return Guide(element=element, targets=targets, scales=scales, orientations=orientations, loop_to=None)


def keys_translate(prim: Usd.Prim) -> bool:
    """The prim's own xformOp:translate is in its op order and time-sampled."""
    x = UsdGeom.Xformable(prim)
    if not x:
        return False
    ops = [op for op in x.GetOrderedXformOps() if op.GetOpName() == TRANSLATE]
    return bool(ops) and ops[0].GetNumTimeSamples() > 0


def read_path(ctx: LoadContext, prim: Usd.Prim, element: Element, container: Container) -> tuple[Element, np.ndarray]:
    """The guide's targets, from apak:guide:targets or from its translate keys (the module
    docstring); with the latter, the element without them as its own translate animation."""
    tv = typed_value(ctx, prim, TARGETS)
    targets = np.array(tv if tv is not None else [], dtype=np.float64).reshape(-1, 3)
    if not keys_translate(prim):
        return element, check_targets(ctx, prim, container, targets, TARGETS)
    if len(targets):
        raise ctx.error(
            f"is authored and {TRANSLATE} is time-sampled too: a guide's path is one or the "
            "other; remove the targets to follow the translate keys, or the keys to follow the "
            "targets",
            prim,
            TARGETS,
        )
    # read_element read the keys as (t, x, y) rows, clamped to the time range.
    keyed = element.transform.translate[:, [1, 2, 0]].copy()
    element = replace(element, transform=replace(element.transform, translate=np.zeros((0, 3))))
    return element, check_targets(ctx, prim, container, keyed, TRANSLATE)


def check_targets(ctx: LoadContext, prim: Usd.Prim, container: Container, targets: np.ndarray, name: str) -> np.ndarray:
    """(n, 3) rows (x, y, t) checked, t snapped to exactly 0 and 1 at the ends; errors name `name`."""
    from shapely.geometry import Point, Polygon

    if len(targets) == 0:
        raise ctx.error("a guided element needs targets (x, y, t): at least one at t = 0 and one at t = 1", prim, name)
    if not is_finite(targets):
        raise ctx.error("has NaN or infinite values", prim, name)
    t = targets[:, 2]
    if abs(t[0]) > 1e-6:
        raise ctx.error(f"must start at t = 0, starts at t = {t[0]:g}", prim, name)
    if abs(t[-1] - 1) > 1e-6:
        raise ctx.error(f"must end at t = 1, ends at t = {t[-1]:g}", prim, name)
    if len(targets) < 2:
        raise ctx.error("needs at least two targets, at t = 0 and t = 1", prim, name)
    d = np.diff(t)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise ctx.error(
            f"t must be strictly increasing; target {k + 1} has t = {t[k + 1]:g} after t = {t[k]:g}", prim, name
        )
    targets[0, 2], targets[-1, 2] = 0.0, 1.0
    for k, (x, y, tt) in enumerate(targets):
        # An animated container is tested where it is at the target's own time.
        outer, holes = container.at(tt)
        tol = 1e-6 * max(float(np.ptp(outer, axis=0).max()), 1e-300)
        if not Polygon(outer, holes).buffer(tol).covers(Point(x, y)):
            raise ctx.error(
                f"target {k} ({x:g}, {y:g}) at t = {tt:g} is outside the container {container.prim_path}", prim, name
            )
    return targets


def per_target(ctx: LoadContext, prim: Usd.Prim, attr: str, n_targets: int) -> np.ndarray | None:
    """A float[] with one finite value per target, or None when empty."""
    v = typed_value(ctx, prim, attr)
    a = np.array(v if v is not None else [], dtype=np.float64).reshape(-1)
    if len(a) == 0:
        return None
    if len(a) != n_targets:
        raise ctx.error(f"has {len(a)} values for {n_targets} targets; give one per target or none", prim, attr)
    if not is_finite(a):
        raise ctx.error("has NaN or infinite values", prim, attr)
    return a


def check_loops(ctx: LoadContext, prims: list[Usd.Prim], guides: list[Guide], options: Options) -> None:
    """Resolve apak:guide:loopTo into Guide.loop_to, checking the loops are one-to-one."""
    name = "apak:guide:loopTo"
    by_path = {p.GetPath(): g for p, g in zip(prims, guides)}
    partner_of: dict[str, str] = {}
    set_on = []
    for p, g in zip(prims, guides):
        for spec in authored_specs(p, name):
            if not isinstance(spec, Sdf.RelationshipSpec):
                raise ctx.error("must be a relationship (rel) to a guided element", p, name)
        rel = p.GetRelationship(name)
        targets = rel.GetTargets() if rel else []
        if not targets:
            continue
        if len(targets) > 1:
            raise ctx.error(f"has {len(targets)} targets; a guide loops to exactly one guided element", p, name)
        target = targets[0]
        partner = by_path.get(target)
        if partner is None:
            tp = ctx.stage.GetPrimAtPath(target)
            what = "does not exist" if not tp else f"is not a guided element (needs {ELEMENT_API} and {GUIDE_API})"
            raise ctx.error(f"target {target} {what}", p, name)
        if partner.name in partner_of:
            raise ctx.error(
                f"loops to {partner.name}, as {partner_of[partner.name]} does; loops must be one-to-one", p, name
            )
        partner_of[partner.name] = g.name
        g.loop_to = partner.name
        set_on.append(g)
    if options.loop and set_on and len(set_on) != len(guides):
        for p, g in zip(prims, guides):
            if g.loop_to is None:
                raise ctx.error(
                    "has no loopTo while other guides do: with the loop option, set loopTo on every guide "
                    "(to itself to loop alone) so the loops form a permutation",
                    p,
                    name,
                )
