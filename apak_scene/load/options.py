"""ApakSceneAPI: the packing options, read from the settings prim and range-checked.

Settings: the one prim with `ApakSceneAPI` (by convention a `PhysicsScene` prim, or the
default prim). Without one, every option takes its schema fallback (= `Options()`); two or
more is an error.

Frames and frame rate default from the stage itself, so that a scene packs into as many frames
as it plays time codes, at its own rate: without an authored `apak:option:frames`, a stage with
a time range packs end - start frames (rounded, at least 1); without an authored
`apak:option:framesPerSecond`, a stage that authors timeCodesPerSecond (or framesPerSecond)
plays at that rate. A stage with neither keeps the schema fallbacks (500 frames at 30).
"""

from __future__ import annotations

import math
import re
from dataclasses import fields

from pxr import Usd

from ..errors import SceneError
from ..scene import AUTO_COARSE, BOUNDARY_SAMPLINGS, Options, Scene
from .attributes import flag, number, typed_value
from .schema import SCENE_API, camel_to_snake, schema_definition, snake_to_camel
from .stage import LoadContext

# Refuse scenes whose model would need more memory than this (bytes).
MEMORY_LIMIT = 64 * 2**30
MAX_SLICES = 10_000
MAX_FRAMES = 100_000
MAX_ELEMENTS = 100_000
MAX_TIME_PROBES = 3
MAX_OUTLINE_PROBES = 3
BYTES_PER_VERTEX = 256  # state, forces, ~7 springs and envelope share per vertex

# Allowed values of apak:option:mirror (as the schema's allowedTokens).
MIRRORS = ("none", "x", "y")


def option_attributes() -> dict[str, str]:
    """apak:option:* and apak:force:* attribute names -> Options field names."""
    d = schema_definition(SCENE_API)
    return {n: camel_to_snake(n.split(":")[-1]) for n in d.GetPropertyNames()}


def check_options(o: Options, file: str = "", prim: str = "") -> None:
    """The range checks of every option; SceneError naming the attribute.

    `load` runs them on what a stage authors; run them again on options changed after
    loading (command-line overrides such as --slices and --frames), before any work starts."""

    def bad(fname, msg):
        kind = "force:" if fname.startswith(("k_", "repulsion")) else "option:"
        return SceneError(msg, file=file, prim=prim, attribute="apak:" + kind + snake_to_camel(fname))

    for f in fields(Options):
        v = getattr(o, f.name)
        if isinstance(v, float) and not math.isfinite(v):
            raise bad(f.name, f"must be finite, got {v}")
    if o.slices < 1:
        raise bad("slices", f"must be >= 1 (1 is a static packing), got {o.slices}")
    if o.slices > MAX_SLICES:
        est = o.slices * 26 * BYTES_PER_VERTEX
        raise bad(
            "slices", f"{o.slices} slices would need about {est / 2**20:.0f} MiB per element; the limit is {MAX_SLICES}"
        )
    if o.frames < 1:
        raise bad("frames", f"must be >= 1, got {o.frames}")
    if o.frames > MAX_FRAMES:
        raise bad(
            "frames",
            f"{o.frames} frames would need about {o.frames * 26 * 16 / 2**20:.0f} MiB of "
            f"rendered positions per element; the limit is {MAX_FRAMES}",
        )
    if o.max_iterations < 1:
        raise bad("max_iterations", f"must be >= 1, got {o.max_iterations}")
    if o.coarse_slices < AUTO_COARSE or o.coarse_slices == 1 or (o.slices > 1 and o.coarse_slices >= o.slices):
        raise bad(
            "coarse_slices",
            f"must be -1 (automatic), 0 (off) or from 2 to slices - 1 = {o.slices - 1}, got {o.coarse_slices}",
        )
    if o.stall_window < 0:
        raise bad("stall_window", f"must be >= 0 (0 is off), got {o.stall_window}")
    if o.secondary_elements < -1:
        raise bad(
            "secondary_elements", f"must be -1 (every tube found), 0 (off) or a count, got {o.secondary_elements}"
        )
    if not 0 <= o.time_probes <= MAX_TIME_PROBES:
        raise bad("time_probes", f"must be from 0 (slice vertices only) to {MAX_TIME_PROBES}, got {o.time_probes}")
    if not 0 <= o.outline_probes <= MAX_OUTLINE_PROBES:
        raise bad(
            "outline_probes", f"must be from 0 (outline vertices only) to {MAX_OUTLINE_PROBES}, got {o.outline_probes}"
        )
    if o.refine_iterations < 1:
        raise bad("refine_iterations", f"must be >= 1, got {o.refine_iterations}")
    if o.seed < 0:
        raise bad("seed", f"must be >= 0, got {o.seed}")
    if o.element_count < 0:
        raise bad("element_count", f"must be >= 0, got {o.element_count}")
    if o.element_count > MAX_ELEMENTS:
        raise bad("element_count", f"must be <= {MAX_ELEMENTS}, got {o.element_count}")
    if o.boundary_samples < 3:
        raise bad("boundary_samples", f"must be >= 3, got {o.boundary_samples}")
    if o.boundary_samples > 10_000:
        raise bad("boundary_samples", f"must be <= 10000, got {o.boundary_samples}")
    for fname in (
        "timestep",
        "velocity_cap",
        "initial_scale",
        "max_scale",
        "cell_size",
        "interior_spacing",
        "frames_per_second",
        "repulsion_softness",
    ):
        if getattr(o, fname) <= 0:
            raise bad(fname, f"must be > 0, got {getattr(o, fname)}")
    for fname in (
        "growth_rate",
        "growth_threshold",
        "stop_distance",
        "density",
        "stall_growth",
        "growth_spread",
        "max_slice_drift",
    ):
        if getattr(o, fname) < 0:
            raise bad(fname, f"must be >= 0, got {getattr(o, fname)}")
    for f in fields(Options):
        if f.name.startswith("k_") and getattr(o, f.name) < 0:
            raise bad(f.name, f"must be >= 0, got {getattr(o, f.name)}")
    if o.interior_spacing < 1e-3:
        square = o.interior_spacing * o.interior_spacing  # float ** raises OverflowError; * underflows to 0
        per_slice = 1 / square if square > 0 else math.inf
        raise bad(
            "interior_spacing",
            f"must be >= 0.001 (about {per_slice:.0f} interior vertices per slice otherwise), got {o.interior_spacing}",
        )
    if not re.fullmatch(r"cpu|cuda(:\d+)?", o.device):
        raise bad("device", f"must be 'cpu', 'cuda' or 'cuda:N', got {o.device!r}")
    if o.mirror not in MIRRORS:
        raise bad("mirror", f"must be one of {', '.join(MIRRORS)}, got {o.mirror!r}")
    if o.boundary_sampling not in BOUNDARY_SAMPLINGS:
        raise bad("boundary_sampling", f"must be one of {', '.join(BOUNDARY_SAMPLINGS)}, got {o.boundary_sampling!r}")


def read_settings(ctx: LoadContext, prims: list[Usd.Prim]) -> tuple[str, Options]:
    """The settings prim's path (the default prim's without one) and its options."""
    settings = [p for p in prims if p.HasAPI(SCENE_API)]
    if len(settings) > 1:
        raise ctx.error(
            f"{SCENE_API} is applied to more than one prim (also {settings[0].GetPath()}); keep one settings prim",
            settings[1],
            "apiSchemas",
        )
    if settings:
        return str(settings[0].GetPath()), read_options(ctx, settings[0])
    dp = ctx.stage.GetDefaultPrim()
    return (str(dp.GetPath()) if dp else ""), Options(**stage_timing(ctx, None))


FRAMES = "apak:option:frames"
FRAMES_PER_SECOND = "apak:option:framesPerSecond"


def frames_of_time_range(start: float, end: float) -> int:
    """The frames a time range packs into when the scene authors none: one per time code."""
    return max(1, int(round(end - start)))


def stage_timing(ctx: LoadContext, prim: Usd.Prim | None) -> dict:
    """frames and frames_per_second from the stage's time range and rate, for those of the two
    options the settings `prim` (None: there is none) does not author."""

    def authored(name: str) -> bool:
        return prim is not None and prim.GetAttribute(name).HasAuthoredValue()

    out = {}
    if ctx.has_range and not authored(FRAMES):
        frames = frames_of_time_range(ctx.start, ctx.end)
        if frames > MAX_FRAMES:
            raise ctx.error(
                f"the time range {ctx.start:g} .. {ctx.end:g} gives {frames} frames (one per time "
                f"code), more than the limit {MAX_FRAMES}; author {FRAMES}",
                "/",
                "endTimeCode",
            )
        out["frames"] = frames
    if ctx.has_rate and not authored(FRAMES_PER_SECOND):
        out["frames_per_second"] = ctx.time_codes_per_second
    return out


def read_options(ctx: LoadContext, prim: Usd.Prim) -> Options:
    defaults = Options()
    values = {}
    for name, fname in option_attributes().items():
        default = getattr(defaults, fname)
        if isinstance(default, bool):
            v = flag(ctx, prim, name)
        elif isinstance(default, int):
            v = number(ctx, prim, name, int)
        elif isinstance(default, float):
            v = number(ctx, prim, name, float)
        else:
            v = typed_value(ctx, prim, name)
            if not isinstance(v, str):
                raise ctx.error(f"must be a token, got {v!r}", prim, name)
            v = str(v)
        values[fname] = v
    values.update(stage_timing(ctx, prim))
    o = Options(**values)
    check_options(o, file=ctx.file, prim=str(prim.GetPath()))
    return o


def check_budget(ctx: LoadContext, scene: Scene) -> None:
    """The model the options ask for (elements x slices x vertices) fits in MEMORY_LIMIT."""
    o = scene.options
    from shapely.geometry import Polygon

    n = len(scene.guides)
    if o.element_count > 0:
        n += o.element_count
    elif o.density > 0:
        area = Polygon(scene.container.outer, scene.container.holes).area
        drawn = o.density * area
        if drawn > MAX_ELEMENTS:
            raise ctx.error(
                f"density {o.density} x container area {area:.4g} = {drawn:.3g} elements; the limit is {MAX_ELEMENTS}",
                scene.settings_prim,
                "apak:option:density",
            )
        n += int(math.ceil(drawn))
    per_slice = o.boundary_samples + 0.5 / (o.interior_spacing * o.interior_spacing)
    est = max(n, 1) * o.slices * per_slice * BYTES_PER_VERTEX
    if est > MEMORY_LIMIT:
        raise ctx.error(
            f"{max(n, 1)} elements x {o.slices} slices x ~{per_slice:.0f} vertices per slice would need about "
            f"{est / 2**30:.0f} GiB; the limit is {MEMORY_LIMIT / 2**30:.0f} GiB",
            scene.settings_prim,
            "apak:option:slices",
        )
