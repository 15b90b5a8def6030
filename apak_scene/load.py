"""Load and validate an AnimationPak USD stage into a plain `Scene`.

`load(path)` opens the stage, checks it and returns a `Scene` (see scene.py);
any problem raises `SceneError` naming the file, the prim path and the
attribute, in one line. `summarize(scene)` is the text `apak validate` prints.

Stage layout convention
-----------------------
Only defined, active prims count (`stage.Traverse()`, instance proxies
included): `class` prims are skipped, but what they hold reaches the prims
that `inherits` from them, and referenced element libraries compose as usual.

* Settings: the one prim with `ApakSceneAPI` (by convention a `PhysicsScene`
  prim, or the default prim). Without one, every option takes its schema
  fallback (= `Options()`); two or more is an error.
* Container: the one `BasisCurves` prim with `ApakContainerAPI`: linear
  curves, each closed (wrap "periodic", or first point == last point), at
  least 3 distinct points, simple, non-zero area. The curve of largest area is
  the outer loop (returned counter-clockwise), every other curve a hole
  (returned clockwise) that must lie inside the outer loop without touching
  another hole. Points are in scene units; the prim's world transform applies
  and must not be animated; nor may the curves. `apak:container:mask` is
  returned resolved to a file path when the asset exists, as authored if not.
  `apak:container:orientationField` is none, radial, tangential or grid; a
  grid is `orientationGrid` (float2[], row-major, rows * cols non-zero
  finite vectors) with `orientationGridSize` (rows, cols), each at least 2,
  returned as a (rows, cols, 2) array; grid values with another field are
  an error. Elements with orientation "field" need a field.
* Mirror (`apak:option:mirror` x or y): the container, holes included, must
  equal its reflection about the line through its bounding-box centre
  (symmetric difference below 1e-6 of its area).
* Elements: prims with `ApakElementAPI`. Without `ApakGuideAPI` they form the
  library; with it they are guided instances (`ApakGuideAPI` without
  `ApakElementAPI` is an error). An element's name is its prim name, unique
  across the scene. Its artwork is its descendant `BasisCurves` prims (the
  element prim itself included if it is one) in prim order = paint order: each
  one `VectorPath`, one curve per subpath, even-odd fill, colour from
  `primvars:displayColor` (grey when unset). Points are in the element prim's
  local space: its ancestors' transforms are ignored, static transforms of
  prims between the element and a curve apply. Elements must not nest.
* Keyframed outlines: time samples on a curve's `points` (every key the same
  `curveVertexCounts`). Transform animation: time samples on the element
  prim's own xformOps, in the order translate, rotate, scale:
  `xformOp:translate` (x, y), `xformOp:rotateZ` degrees (or the z of
  `xformOp:rotateXYZ`, whose x and y must be 0), `xformOp:scale` (x, y).
  A `xformOp:translate:pivot` pair is accepted and ignored: the transform is
  always about the element's rest centroid (scene.TransformKeys).
  An op or attribute with no time samples gives one key at t = 0.
* Time: stage time code c maps to t = (c - start) / (end - start) with the
  stage's startTimeCode and endTimeCode; samples outside [start, end] are
  clamped: the animation is cut at the range ends (the value USD interpolates
  there becomes the end key). Time samples need a range with end > start.
* Guides: `apak:guide:targets` (x, y, t) in scene units, at least two, t
  strictly increasing from 0 to 1, every (x, y) inside the container; scales
  and orientations empty or one per target.
* Loops (`apak:guide:loopTo`): at most one target, a guided element; no two
  guides loop to the same partner. With `apak:option:loop` on, a guide without
  loopTo loops to itself (Guide.loop_to = None) -- unless any guide sets
  loopTo, in which case every guide must set it (to itself to loop alone), so
  the loops form a one-to-one permutation. With the loop option off loopTo is
  checked the same way but has no effect.
* Geometry attributes must have their UsdGeom types (`points` point3f[] or
  another 3-vector array, `curveVertexCounts` int[], `displayColor` a colour
  array, xformOps their vector or scalar types) and every op named in
  `xformOpOrder` must be authored. Coordinates, after transforms, and
  transform values are finite and at most MAX_COORDINATE (1e9) in magnitude;
  the stage's start and end time codes are finite.
* Every `apak:` property must be one of the schema's, of the schema's type
  (float for double and string for token are accepted), on a prim that
  applies its schema, finite, in range, and not time-sampled (except where
  animation is meant: points and xformOps). Unknown `Apak...API` names in
  `apiSchemas` are errors too, to catch typos.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from dataclasses import fields

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom

from .errors import SceneError
from .polygon import signed_area
from .scene import Container, Element, Guide, Options, PathKey, Scene, TransformKeys, VectorPath

SCENE_API = "ApakSceneAPI"
CONTAINER_API = "ApakContainerAPI"
ELEMENT_API = "ApakElementAPI"
GUIDE_API = "ApakGuideAPI"
SCHEMAS = (SCENE_API, CONTAINER_API, ELEMENT_API, GUIDE_API)

# Refuse scenes whose model would need more memory than this (bytes).
MEMORY_LIMIT = 64 * 2**30
MAX_SLICES = 10_000
MAX_FRAMES = 100_000
MAX_ELEMENTS = 100_000
MAX_TIME_PROBES = 3
# Coordinates (scene units, after transforms) beyond this are refused: their squares and the packed
# stage's float32 points would overflow long before, and no real scene is a billion units wide.
MAX_COORDINATE = 1e9
_BYTES_PER_VERTEX = 256  # state, forces, ~7 springs and envelope share per vertex

_DEFAULT_COLOR = np.array([0.5, 0.5, 0.5])

# Authored type names accepted for each schema type (the schema's own first).
_COMPATIBLE = {
    "double": {"double", "float", "half"},
    "float": {"float", "double", "half"},
    "int": {"int", "int64"},
    "bool": {"bool"},
    "token": {"token", "string"},
    "asset": {"asset"},
    "float3[]": {"float3[]", "double3[]", "point3f[]", "point3d[]", "vector3f[]", "vector3d[]"},
    "float[]": {"float[]", "double[]"},
    "float2[]": {"float2[]", "double2[]", "half2[]"},
    "int2": {"int2"},
}

# Allowed values of the token attributes (as the schema's allowedTokens).
ORIENTATION_FIELDS = ("none", "radial", "tangential", "grid")
MIRRORS = ("none", "x", "y")
ELEMENT_ORIENTATIONS = ("random", "preferred", "field")


# Authored type names accepted for the UsdGeom attributes the loader reads (the schema's own first).
_POINTS_TYPES = ("point3f[]", "point3d[]", "point3h[]", "float3[]", "double3[]", "half3[]", "vector3f[]",
                 "vector3d[]")
_COUNTS_TYPES = ("int[]", "int64[]")
_COLOR_TYPES = ("color3f[]", "color3d[]", "color3h[]", "float3[]", "double3[]", "half3[]", "color3f", "color3d",
                "float3", "double3")
_TOKEN_TYPES = ("token", "string")
_SCALAR_OP_TYPES = ("double", "float", "half")
_VEC3_OP_TYPES = ("double3", "float3", "half3")


def camel_to_snake(name: str) -> str:
    """`velocityCap` -> `velocity_cap`, `kNegativeSpace` -> `k_negative_space`."""
    return re.sub(r"(?<!^)([A-Z])", r"_\1", name).lower()


def snake_to_camel(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(w[:1].upper() + w[1:] for w in rest)


def schema_definition(schema: str) -> Usd.PrimDefinition:
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(schema)
    if d is None:  # only when the plugin failed to register; apak_scene's import prevents it
        raise SceneError(f"the {schema} schema is not registered; import apak_scene first")
    return d


def option_attributes() -> dict[str, str]:
    """apak:option:* and apak:force:* attribute names -> Options field names."""
    d = schema_definition(SCENE_API)
    return {n: camel_to_snake(n.split(":")[-1]) for n in d.GetPropertyNames()}


def _schema_properties() -> dict[str, str]:
    """Every apak: property name -> the schema that defines it."""
    out = {}
    for s in SCHEMAS:
        for n in schema_definition(s).GetPropertyNames():
            out[n] = s
    return out


# --------------------------------------------------------------------------- opening


def _tf_message(exc: Exception) -> str:
    """The first (root-cause) message of a Tf error, on one line."""
    text = str(exc).strip()
    msgs = []
    for chunk in re.split(r"Error in '[^']*'", text):
        if " : " in chunk:
            msg = chunk.split(" : ", 1)[1].strip().strip("'").strip()
            if msg:
                msgs.append(msg)
    msg = msgs[0] if msgs else text
    return " ".join(msg.split())[:300] or type(exc).__name__


class _QuietStderr:
    """Swallow what USD prints on the C++ side while composing: the CLI reports one line."""

    def __enter__(self):
        try:
            self._saved = os.dup(2)
            self._sink = tempfile.TemporaryFile()
            os.dup2(self._sink.fileno(), 2)
        except OSError:
            self._saved = None
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            os.dup2(self._saved, 2)
            os.close(self._saved)
            self._sink.close()
        return False


def open_stage(path: str) -> Usd.Stage:
    """Open a USD file, turning every way it can fail into a SceneError."""
    if not os.path.exists(path):
        raise SceneError("file not found", file=path)
    if os.path.isdir(path):
        raise SceneError("is a folder, not a USD file", file=path)
    if not os.access(path, os.R_OK):
        raise SceneError("file is not readable (permission denied)", file=path)
    ext = os.path.splitext(path)[1].lstrip(".")
    if not ext or Sdf.FileFormat.FindByExtension(ext) is None:
        raise SceneError(f"not a USD file (unknown extension '.{ext}'; use .usda, .usdc or .usd)", file=path)
    # A layer USD still holds from an earlier open would shadow a file rewritten since.
    cached = Sdf.Layer.Find(path)
    if cached is not None and not cached.dirty:
        try:
            cached.Reload()
        except Tf.ErrorException:
            pass
    try:
        with _QuietStderr():
            stage = Usd.Stage.Open(path)
    except Tf.ErrorException as e:
        raise SceneError(f"not a readable USD file: {_tf_message(e)}", file=path) from None
    except Exception as e:  # pxr raises a few other types for corrupt crate files
        raise SceneError(f"not a readable USD file: {e}", file=path) from None
    if stage is None:
        raise SceneError("not a readable USD file", file=path)
    return stage


def _check_composition(stage: Usd.Stage, file: str) -> None:
    """Missing sublayers, references and payloads are errors, not silent holes."""
    root = stage.GetRootLayer()
    for layer in stage.GetLayerStack(includeSessionLayers=False):
        for sub in layer.subLayerPaths:
            resolved = Sdf.ComputeAssetPathRelativeToLayer(layer, sub)
            if Sdf.Layer.FindOrOpen(resolved) is None:
                raise SceneError(
                    f"sublayer @{sub}@ not found", file=layer.realPath or file, prim="/", attribute="subLayers"
                )
    errors = stage.GetCompositionErrors()
    if errors:
        e = errors[0]
        kind = str(e.errorType).split("_")[-1]
        attr = "payload" if "payload" in str(e).lower() else "references"
        if "sublayer" in kind.lower():
            attr = "subLayers"
        elif "inherit" in str(e).lower():
            attr = "inherits"
        msg = " ".join(str(e).split())
        try:
            prim = str(e.rootSite.path)
        except Exception:
            prim = ""
        raise SceneError(f"composition error ({kind}): {msg}", file=root.realPath or file, prim=prim, attribute=attr)


# --------------------------------------------------------------------------- loading


def load(path) -> Scene:
    """Open, check and convert the stage at `path` into a `Scene`."""
    path = os.fspath(path)
    stage = open_stage(path)
    return load_stage(stage, file=path)


def load_stage(stage: Usd.Stage, file: str = "") -> Scene:
    """Check and convert an open stage (e.g. an in-memory one) into a `Scene`."""
    file = file or stage.GetRootLayer().realPath or stage.GetRootLayer().identifier
    try:
        _check_composition(stage, file)
        return _Loader(stage, file).run()
    except SceneError as e:
        raise e.with_file(file) from None
    except Tf.ErrorException as e:
        raise SceneError(f"USD error: {_tf_message(e)}", file=file) from None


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
        est = o.slices * 26 * _BYTES_PER_VERTEX
        raise bad("slices", f"{o.slices} slices would need about {est / 2**20:.0f} MiB per element; "
                            f"the limit is {MAX_SLICES}")
    if o.frames < 1:
        raise bad("frames", f"must be >= 1, got {o.frames}")
    if o.frames > MAX_FRAMES:
        raise bad("frames", f"{o.frames} frames would need about {o.frames * 26 * 16 / 2**20:.0f} MiB of "
                            f"rendered positions per element; the limit is {MAX_FRAMES}")
    if o.max_iterations < 1:
        raise bad("max_iterations", f"must be >= 1, got {o.max_iterations}")
    if o.coarse_slices < 0 or o.coarse_slices == 1 or (o.slices > 1 and o.coarse_slices >= o.slices):
        raise bad("coarse_slices", f"must be 0 (off) or from 2 to slices - 1 = {o.slices - 1}, got {o.coarse_slices}")
    if o.stall_window < 0:
        raise bad("stall_window", f"must be >= 0 (0 is off), got {o.stall_window}")
    if not 0 <= o.time_probes <= MAX_TIME_PROBES:
        raise bad("time_probes", f"must be from 0 (slice vertices only) to {MAX_TIME_PROBES}, got {o.time_probes}")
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
    for fname in ("timestep", "velocity_cap", "initial_scale", "max_scale", "cell_size", "interior_spacing",
                  "frames_per_second", "repulsion_softness"):
        if getattr(o, fname) <= 0:
            raise bad(fname, f"must be > 0, got {getattr(o, fname)}")
    for fname in ("growth_rate", "growth_threshold", "stop_distance", "density", "stall_growth", "growth_spread"):
        if getattr(o, fname) < 0:
            raise bad(fname, f"must be >= 0, got {getattr(o, fname)}")
    for f in fields(Options):
        if f.name.startswith("k_") and getattr(o, f.name) < 0:
            raise bad(f.name, f"must be >= 0, got {getattr(o, f.name)}")
    if o.interior_spacing < 1e-3:
        square = o.interior_spacing * o.interior_spacing  # float ** raises OverflowError; * underflows to 0
        per_slice = 1 / square if square > 0 else math.inf
        raise bad("interior_spacing", f"must be >= 0.001 (about {per_slice:.0f} interior vertices per slice "
                                      f"otherwise), got {o.interior_spacing}")
    if not re.fullmatch(r"cpu|cuda(:\d+)?", o.device):
        raise bad("device", f"must be 'cpu', 'cuda' or 'cuda:N', got {o.device!r}")
    if o.mirror not in MIRRORS:
        raise bad("mirror", f"must be one of {', '.join(MIRRORS)}, got {o.mirror!r}")


def _finite(a) -> bool:
    return bool(np.all(np.isfinite(np.asarray(a, dtype=np.float64))))




class _Loader:
    def __init__(self, stage: Usd.Stage, file: str):
        self.stage = stage
        self.file = file
        self.props = _schema_properties()
        self.start = float(stage.GetStartTimeCode())
        self.end = float(stage.GetEndTimeCode())
        for name, code in (("startTimeCode", self.start), ("endTimeCode", self.end)):
            if not math.isfinite(code):
                raise self.err(f"must be finite, got {code}", "/", name)
        self.has_range = stage.HasAuthoredTimeCodeRange() and self.end > self.start

    # -- helpers ---------------------------------------------------------------

    def err(self, msg, prim=None, attribute=""):
        p = str(prim.GetPath()) if isinstance(prim, Usd.Prim) else (str(prim) if prim else "")
        return SceneError(msg, file=self.file, prim=p, attribute=attribute)

    def t_of(self, code: float) -> float:
        return (code - self.start) / (self.end - self.start)

    def sample_codes(self, attr: Usd.Attribute, prim) -> list[float] | None:
        """Time codes to read keys at, within [start, end]; None if not time-sampled."""
        times = list(attr.GetTimeSamples())
        if not times:
            return None
        if not self.has_range:
            raise self.err(
                "is time-sampled but the stage has no time range: set startTimeCode < endTimeCode "
                "(stage time maps to animation t in [0, 1] through them)",
                prim,
                attr.GetName(),
            )
        codes = [c for c in times if self.start <= c <= self.end]
        if any(c < self.start for c in times) and (not codes or codes[0] != self.start):
            codes.insert(0, self.start)
        if any(c > self.end for c in times) and (not codes or codes[-1] != self.end):
            codes.append(self.end)
        return codes

    def specs(self, prim: Usd.Prim, name: str):
        out = []
        for ps in prim.GetPrimStack():
            spec = ps.properties.get(name)
            if spec is not None:
                out.append(spec)
        return out

    def check_magnitude(self, a: np.ndarray, prim, attribute: str, when: str = "") -> None:
        """Finite values (checked before) no larger than MAX_COORDINATE in magnitude."""
        a = np.asarray(a, dtype=np.float64)
        big = float(np.max(np.abs(a))) if a.size else 0.0
        if not big <= MAX_COORDINATE:
            raise self.err(f"has values beyond {MAX_COORDINATE:g} in magnitude{when} (largest {big:.3g})", prim,
                           attribute)

    def check_type(self, prim: Usd.Prim, name: str, allowed: tuple[str, ...]) -> None:
        """Every authored opinion on attribute `name` has one of the `allowed` type names.

        USD reports the schema's type for a built-in attribute whatever was authored, and
        hands back the authored value (a string for `string points = "..."`), so the specs
        are what tells a wrong type."""
        for spec in self.specs(prim, name):
            if not isinstance(spec, Sdf.AttributeSpec):
                raise self.err(f"must be an attribute of type {allowed[0]}, not a relationship", prim, name)
            got = str(spec.typeName)
            if got not in allowed:
                raise self.err(f"has type {got}, expected {allowed[0]}", prim, name)

    def check_xform_ops(self, prim: Usd.Prim) -> None:
        """xformOpOrder names only authored ops of the right value types (USD would warn and skip them)."""
        if not prim.HasAttribute("xformOpOrder"):
            return
        self.check_type(prim, "xformOpOrder", ("token[]",))
        order = prim.GetAttribute("xformOpOrder").Get() or []
        for entry in order:
            entry = str(entry)
            if entry == "!resetXformStack!":
                continue
            name = entry[len("!invert!"):] if entry.startswith("!invert!") else entry
            if not prim.HasAttribute(name) or not self.specs(prim, name):
                raise self.err(f"names {name}, which is not authored on the prim", prim, "xformOpOrder")
            parts = name.split(":")
            kind = parts[1] if len(parts) > 1 else ""
            if kind in ("translate", "scale") or (kind.startswith("rotate") and len(kind) == 9):
                allowed = _VEC3_OP_TYPES  # translate, scale, rotateXYZ and the other three-axis orders
            elif kind in ("rotateX", "rotateY", "rotateZ"):
                allowed = _SCALAR_OP_TYPES
            elif kind == "transform":
                allowed = ("matrix4d",)
            elif kind == "orient":
                allowed = ("quatd", "quatf", "quath")
            else:
                raise self.err(f"names {name}, which is not an xformOp", prim, "xformOpOrder")
            self.check_type(prim, name, allowed)

    def typed_value(self, prim: Usd.Prim, name: str, allow_samples: bool = False):
        """The composed value of schema attribute `name`, with its authored type checked."""
        schema = self.props[name]
        expected = str(schema_definition(schema).GetSchemaAttributeSpec(name).typeName)
        ok = _COMPATIBLE.get(expected, {expected})
        for spec in self.specs(prim, name):
            if not isinstance(spec, Sdf.AttributeSpec):
                raise self.err(f"must be an attribute of type {expected}, not a relationship", prim, name)
            got = str(spec.typeName)
            if got not in ok:
                raise self.err(f"has type {got}, expected {expected}", prim, name)
        attr = prim.GetAttribute(name)
        if not allow_samples and attr.GetNumTimeSamples() > 0:
            raise self.err("must not be time-sampled (animated); author a default value", prim, name)
        value = attr.Get()
        if value is None:
            value = schema_definition(schema).GetAttributeFallbackValue(name)
        return value

    def number(self, prim, name, kind, *, lo=None, lo_open=False, hi=None):
        v = self.typed_value(prim, name)
        if kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise self.err(f"must be an integer, got {v!r}", prim, name)
            v = int(v)
        else:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.err(f"must be a number, got {v!r}", prim, name)
            v = float(v)
            if not math.isfinite(v):
                raise self.err(f"must be finite, got {v}", prim, name)
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise self.err(f"must be {'>' if lo_open else '>='} {lo}, got {v}", prim, name)
        if hi is not None and v > hi:
            raise self.err(f"must be <= {hi}, got {v}", prim, name)
        return v

    # -- the pass over the stage ------------------------------------------------

    def run(self) -> Scene:
        prims = list(self.stage.Traverse(Usd.TraverseInstanceProxies()))
        for prim in prims:
            self.check_properties(prim)
        settings = [p for p in prims if p.HasAPI(SCENE_API)]
        if len(settings) > 1:
            raise self.err(
                f"{SCENE_API} is applied to more than one prim (also {settings[0].GetPath()}); keep one settings prim",
                settings[1],
                "apiSchemas",
            )
        if settings:
            settings_prim = str(settings[0].GetPath())
            options = self.read_options(settings[0])
        else:
            dp = self.stage.GetDefaultPrim()
            settings_prim = str(dp.GetPath()) if dp else ""
            options = Options()

        container = self.read_container([p for p in prims if p.HasAPI(CONTAINER_API)])
        self.check_mirror(container, options, settings_prim)

        elements = [p for p in prims if p.HasAPI(ELEMENT_API)]
        for p in prims:
            if p.HasAPI(GUIDE_API) and not p.HasAPI(ELEMENT_API):
                raise self.err(f"{GUIDE_API} needs {ELEMENT_API} on the same prim", p, "apiSchemas")
        element_paths = {p.GetPath() for p in elements}
        for p in elements:
            a = p.GetParent()
            while a and not a.IsPseudoRoot():
                if a.GetPath() in element_paths:
                    raise self.err(f"element inside element {a.GetPath()}; elements must not nest", p, "apiSchemas")
                a = a.GetParent()
        names: dict[str, str] = {}
        for p in elements:
            if p.GetName() in names:
                raise self.err(
                    f"duplicate element name '{p.GetName()}' (also {names[p.GetName()]}); element names must be unique",
                    p,
                )
            names[p.GetName()] = str(p.GetPath())

        library = [self.read_element(p) for p in elements if not p.HasAPI(GUIDE_API)]
        guide_prims = [p for p in elements if p.HasAPI(GUIDE_API)]
        guides = [self.read_guide(p, container) for p in guide_prims]
        self.check_loops(guide_prims, guides, options)
        if container.orientation_field == "none":
            for e in library + [g.element for g in guides]:
                if e.orientation == "field":
                    raise self.err(f"is \"field\", but the container {container.prim_path} has no "
                                   "apak:container:orientationField", e.prim_path, "apak:element:orientation")

        scene = Scene(
            path=self.file,
            container=container,
            library=library,
            guides=guides,
            options=options,
            settings_prim=settings_prim,
            start_time_code=self.start,
            end_time_code=self.end,
        )
        self.check_budget(scene, settings_prim)
        if options.element_count > 0 or options.density > 0:
            if not library:
                which = "elementCount" if options.element_count > 0 else "density"
                raise self.err(
                    f"asks for unguided elements but the scene has no library element (a prim with {ELEMENT_API} "
                    f"and without {GUIDE_API})",
                    settings_prim,
                    f"apak:option:{which}",
                )
            if sum(e.weight for e in library) <= 0:
                raise self.err(
                    "every library element has weight 0, so none can be drawn", library[0].prim_path,
                    "apak:element:weight",
                )
        return scene

    def check_properties(self, prim: Usd.Prim) -> None:
        listop = prim.GetMetadata("apiSchemas")
        if listop is not None:
            items = set(listop.ApplyOperations([]) or []) | set(listop.prependedItems) | set(listop.appendedItems)
            for s in sorted(items):
                if s.lower().startswith("apak") and s not in SCHEMAS:
                    raise self.err(f"unknown API schema '{s}' (known: {', '.join(SCHEMAS)})", prim, "apiSchemas")
        for name in prim.GetAuthoredPropertyNames():
            if not name.startswith("apak:"):
                continue
            schema = self.props.get(name)
            if schema is None:
                raise self.err("unknown attribute in the apak: namespace (not in the Apak schema; a typo?)", prim, name)
            if not prim.HasAPI(schema):
                raise self.err(f"belongs to {schema}, which this prim does not apply", prim, name)

    # -- options ----------------------------------------------------------------

    def read_options(self, prim: Usd.Prim) -> Options:
        defaults = Options()
        values = {}
        for name, fname in option_attributes().items():
            default = getattr(defaults, fname)
            if isinstance(default, bool):
                v = self.typed_value(prim, name)
                if not isinstance(v, bool):
                    raise self.err(f"must be a bool, got {v!r}", prim, name)
            elif isinstance(default, int):
                v = self.number(prim, name, int)
            elif isinstance(default, float):
                v = self.number(prim, name, float)
            else:
                v = self.typed_value(prim, name)
                if not isinstance(v, str):
                    raise self.err(f"must be a token, got {v!r}", prim, name)
                v = str(v)
            values[fname] = v
        o = Options(**values)
        check_options(o, file=self.file, prim=str(prim.GetPath()))
        return o

    def check_budget(self, scene: Scene, settings_prim: str) -> None:
        o = scene.options
        from shapely.geometry import Polygon

        n = len(scene.guides)
        if o.element_count > 0:
            n += o.element_count
        elif o.density > 0:
            area = Polygon(scene.container.outer, scene.container.holes).area
            drawn = o.density * area
            if drawn > MAX_ELEMENTS:
                raise self.err(
                    f"density {o.density} x container area {area:.4g} = {drawn:.3g} elements; the limit is "
                    f"{MAX_ELEMENTS}",
                    settings_prim,
                    "apak:option:density",
                )
            n += int(math.ceil(drawn))
        per_slice = o.boundary_samples + 0.5 / (o.interior_spacing * o.interior_spacing)
        est = max(n, 1) * o.slices * per_slice * _BYTES_PER_VERTEX
        if est > MEMORY_LIMIT:
            raise self.err(
                f"{max(n, 1)} elements x {o.slices} slices x ~{per_slice:.0f} vertices per slice would need about "
                f"{est / 2**30:.0f} GiB; the limit is {MEMORY_LIMIT / 2**30:.0f} GiB",
                settings_prim,
                "apak:option:slices",
            )

    # -- curves -------------------------------------------------------------------

    def read_curves(self, prim: Usd.Prim, *, animated: bool, min_points: int = 3):
        """A BasisCurves prim's loops: a list of (t, [loops]) keys; one key when static.

        Loops are (N, 2) float64, the closing duplicate point removed."""
        curves = UsdGeom.BasisCurves(prim)
        self.check_type(prim, "type", _TOKEN_TYPES)
        self.check_type(prim, "wrap", _TOKEN_TYPES)
        self.check_type(prim, "curveVertexCounts", _COUNTS_TYPES)
        self.check_type(prim, "points", _POINTS_TYPES)
        ctype = curves.GetTypeAttr().Get() or "cubic"
        if ctype != "linear":
            raise self.err(f"curves must be linear, got type {ctype!r}", prim, "type")
        wrap = curves.GetWrapAttr().Get() or "nonperiodic"
        counts_attr = curves.GetCurveVertexCountsAttr()
        points_attr = curves.GetPointsAttr()
        codes = self.sample_codes(counts_attr, prim)
        if codes is not None:
            first = list(counts_attr.Get(codes[0]) or [])
            for c in codes:
                if list(counts_attr.Get(c) or []) != first:
                    raise self.err(
                        "keyframes with differing point counts: curveVertexCounts changes over time; every key "
                        "must have the same loops with the same point counts",
                        prim,
                        "curveVertexCounts",
                    )
        counts = [int(c) for c in (counts_attr.Get(codes[0]) if codes else counts_attr.Get()) or []]
        if not counts:
            raise self.err("has no curves (curveVertexCounts is empty)", prim, "curveVertexCounts")
        codes = self.sample_codes(points_attr, prim)
        if codes is not None and not animated:
            raise self.err("must not be animated (points are time-sampled)", prim, "points")
        if codes is None:
            raw = [(0.0, points_attr.Get(), None)]
        else:
            raw = [(self.t_of(c), points_attr.Get(c), c) for c in codes]
        keys = []
        for t, pts, code in raw:
            when = "" if code is None else f" at time code {code:g}"
            if pts is None:
                raise self.err("has no points", prim, "points")
            a = np.array(pts, dtype=np.float64).reshape(-1, 3)[:, :2]
            if len(a) != sum(counts):
                msg = (f"has {len(a)} points{when}, but curveVertexCounts adds up to {sum(counts)}")
                if code is not None:
                    msg = "keyframes with differing point counts: " + msg
                raise self.err(msg, prim, "points")
            if not _finite(a):
                raise self.err(f"has NaN or infinite coordinates{when}", prim, "points")
            self.check_magnitude(a, prim, "points", when)
            loops, i = [], 0
            scale = float(np.ptp(a, axis=0).max()) if len(a) else 0.0
            for k, n in enumerate(counts):
                if n < 0:
                    raise self.err(f"curve {k} has a negative vertex count", prim, "curveVertexCounts")
                loop = a[i:i + n]
                i += n
                if wrap != "periodic":
                    if n < 2 or not np.allclose(loop[0], loop[-1], rtol=0, atol=1e-9 * max(scale, 1.0)):
                        raise self.err(
                            f"curve {k} is open{when}: set wrap = \"periodic\" or repeat the first point at the end",
                            prim,
                            "wrap",
                        )
                    loop = loop[:-1]
                if len(loop) < min_points:
                    raise self.err(f"curve {k} has {len(loop)} distinct points; a closed outline needs at least "
                                   f"{min_points}", prim, "points")
                loops.append(loop.copy())
            keys.append((t, loops))
        return keys

    def relative_transform(self, prim: Usd.Prim, top: Usd.Prim | None, what: str) -> np.ndarray | None:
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
            self.check_xform_ops(p)
            if x.TransformMightBeTimeVarying():
                raise self.err(f"{what} must not be animated by xformOps; animate the element prim or the points",
                               p, "xformOpOrder")
            local = x.GetLocalTransformation(Usd.TimeCode.Default())
            local = np.array(local, dtype=np.float64)
            if not _finite(local):
                raise self.err("has a NaN or infinite transform", p, "xformOpOrder")
            with np.errstate(all="ignore"):  # an overflow shows as a non-finite product, reported below
                m = local if m is None else m @ local
            if x.GetResetXformStack():
                break
        if m is None:
            return None
        if not _finite(m):
            raise self.err("has a NaN or infinite transform", prim, "xformOpOrder")
        if np.allclose(m, np.eye(4)):
            return None
        return np.array([m[0, :2], m[1, :2], m[3, :2]])

    # -- container ---------------------------------------------------------------

    def read_container(self, prims: list[Usd.Prim]) -> Container:
        from shapely.geometry import MultiPoint, Polygon
        from shapely.validation import explain_validity

        if not prims:
            raise self.err(f"no container: apply {CONTAINER_API} to a BasisCurves prim of closed linear curves")
        if len(prims) > 1:
            raise self.err(f"more than one container (also {prims[0].GetPath()})", prims[1], "apiSchemas")
        prim = prims[0]
        mask = None
        v = self.typed_value(prim, "apak:container:mask")
        if v is not None and getattr(v, "path", ""):
            mask = v.resolvedPath or v.path
        if not prim.IsA(UsdGeom.BasisCurves):
            hint = (" (trace the mask into curves first: apak import-svg --container MASK.png)"
                    if mask else "")
            raise self.err(f"{CONTAINER_API} must be applied to a BasisCurves prim, not a "
                           f"'{prim.GetTypeName() or 'typeless'}' prim{hint}", prim, "apiSchemas")
        (_, loops), = self.read_curves(prim, animated=False)
        m = self.relative_transform(prim, None, "the container")
        if m is not None:
            with np.errstate(all="ignore"):
                loops = [lp @ m[:2] + m[2] for lp in loops]
            for lp in loops:
                self.check_magnitude(lp, prim, "xformOpOrder", " after its transform")
        scale = max(float(np.ptp(np.vstack(loops), axis=0).max()), 1e-300)
        polys = []
        for k, lp in enumerate(loops):
            # Collinear points (or a zero scale) first: shapely calls those self-intersecting too.
            if MultiPoint(lp).convex_hull.area <= 1e-12 * scale * scale:
                raise self.err(f"curve {k} has zero area", prim, "points")
            poly = Polygon(lp)
            if not poly.is_valid:
                raise self.err(f"curve {k} is self-intersecting ({explain_validity(poly)})", prim, "points")
            if abs(signed_area(lp)) <= 1e-12 * scale * scale:
                raise self.err(f"curve {k} has zero area", prim, "points")
            polys.append(poly)
        order = sorted(range(len(loops)), key=lambda k: -polys[k].area)
        outer_k = order[0]
        outer = polys[outer_k]
        holes = []
        for k in order[1:]:
            if not outer.contains(polys[k]):
                raise self.err(f"hole (curve {k}) is not inside the outer loop (curve {outer_k})", prim, "points")
            for j in holes:
                if polys[k].intersects(polys[j]):
                    raise self.err(f"holes (curves {j} and {k}) intersect", prim, "points")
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
        field, grid = self.read_orientation_field(prim)
        return Container(prim_path=str(prim.GetPath()), outer=np.ascontiguousarray(out), holes=hole_loops,
                         mask_asset=mask, orientation_field=field, orientation_grid=grid)

    def read_orientation_field(self, prim: Usd.Prim) -> tuple[str, np.ndarray | None]:
        """apak:container:orientationField and, with "grid", the (rows, cols, 2) grid."""
        fname, gname, sname = ("apak:container:orientationField", "apak:container:orientationGrid",
                               "apak:container:orientationGridSize")
        field = self.typed_value(prim, fname)
        if field not in ORIENTATION_FIELDS:
            raise self.err(f"must be one of {', '.join(ORIENTATION_FIELDS)}, got {field!r}", prim, fname)
        raw = self.typed_value(prim, gname)
        vec = np.array(raw if raw is not None else [], dtype=np.float64).reshape(-1, 2)
        size = self.typed_value(prim, sname)
        rows, cols = (int(v) for v in (size if size is not None else (0, 0)))
        if field != "grid":
            if len(vec) or (rows, cols) != (0, 0):
                which = gname if len(vec) else sname
                raise self.err(f"is set but orientationField is '{field}'; set orientationField to \"grid\" "
                               "or remove the grid", prim, which)
            return str(field), None
        if len(vec) == 0:
            raise self.err("orientationField \"grid\" needs a grid: rows * cols direction vectors (x, y), "
                           "with orientationGridSize = (rows, cols)", prim, gname)
        if (rows, cols) == (0, 0):
            raise self.err(f"is unset, but orientationGrid has {len(vec)} vectors; set it to (rows, cols)",
                           prim, sname)
        if rows < 2 or cols < 2:
            raise self.err(f"must be at least (2, 2) (rows, cols), got ({rows}, {cols})", prim, sname)
        if rows * cols != len(vec):
            raise self.err(f"has {len(vec)} vectors, but orientationGridSize ({rows}, {cols}) needs "
                           f"{rows * cols}", prim, gname)
        if not _finite(vec):
            k = int(np.argmax(~np.all(np.isfinite(vec), axis=1)))
            raise self.err(f"has NaN or infinite values (vector {k}, row {k // cols}, column {k % cols})",
                           prim, gname)
        norm = np.hypot(vec[:, 0], vec[:, 1])
        if np.any(norm <= 1e-12 * max(float(norm.max()), 1e-300)):
            k = int(np.argmin(norm))
            raise self.err(f"has a zero vector (vector {k}, row {k // cols}, column {k % cols}); every sample "
                           "needs a direction", prim, gname)
        return "grid", vec.reshape(rows, cols, 2)

    def check_mirror(self, container: Container, options: Options, settings_prim: str) -> None:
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
            raise self.err(f"is '{options.mirror}', but the container {container.prim_path} is not mirror-"
                           f"symmetric about {line} (its reflection differs by {diff / region.area:.3g} of its "
                           "area)", settings_prim, "apak:option:mirror")

    # -- elements ---------------------------------------------------------------

    def read_element(self, prim: Usd.Prim) -> Element:
        offset = self.number(prim, "apak:element:offset", float, lo=0.0)
        weight = self.number(prim, "apak:element:weight", float, lo=0.0)
        orientation = self.typed_value(prim, "apak:element:orientation")
        allowed = ELEMENT_ORIENTATIONS
        if orientation not in allowed:
            raise self.err(f"must be one of {', '.join(allowed)}, got {orientation!r}", prim,
                           "apak:element:orientation")
        angle = self.number(prim, "apak:element:preferredAngle", float)
        torsion = self.typed_value(prim, "apak:element:torsion")
        if not isinstance(torsion, bool):
            raise self.err(f"must be a bool, got {torsion!r}", prim, "apak:element:torsion")

        paths = []
        it = iter(Usd.PrimRange(prim, Usd.TraverseInstanceProxies()))
        for p in it:
            if p != prim and p.HasAPI(CONTAINER_API):
                raise self.err("the container must not be part of an element's artwork", p, "apiSchemas")
            if not p.IsA(UsdGeom.BasisCurves):
                continue
            keys = self.read_curves(p, animated=True)
            m = self.relative_transform(p, prim, "artwork inside an element") if p != prim else None
            if m is not None:
                with np.errstate(all="ignore"):
                    keys = [(t, [lp @ m[:2] + m[2] for lp in loops]) for t, loops in keys]
                for _, loops in keys:
                    for lp in loops:
                        self.check_magnitude(lp, p, "xformOpOrder", " after the transforms below the element")
            for t, loops in keys:
                scale = max(float(np.ptp(np.vstack(loops), axis=0).max()), 1e-300)
                for k, lp in enumerate(loops):
                    if abs(signed_area(lp)) <= 1e-12 * scale * scale:
                        when = "" if len(keys) == 1 else f" at t = {t:g}"
                        raise self.err(f"curve {k} has zero area{when}", p, "points")
            paths.append(VectorPath(
                name=p.GetName(),
                prim_path=str(p.GetPath()),
                color=self.read_color(p),
                keys=[PathKey(t=float(t), loops=loops) for t, loops in keys],
            ))
        if not paths:
            raise self.err("element has no artwork: add BasisCurves prims (closed linear curves) under it", prim)
        return Element(
            name=prim.GetName(),
            prim_path=str(prim.GetPath()),
            paths=paths,
            transform=self.read_transform(prim),
            offset=offset,
            weight=weight,
            orientation=str(orientation),
            preferred_angle=angle,
            torsion=bool(torsion),
        )

    def read_color(self, prim: Usd.Prim) -> np.ndarray:
        pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar("displayColor")
        if not pv or not pv.HasValue():
            return _DEFAULT_COLOR.copy()
        self.check_type(prim, "primvars:displayColor", _COLOR_TYPES)
        v = pv.Get()
        if v is None or len(v) == 0:
            return _DEFAULT_COLOR.copy()
        specs = self.specs(prim, "primvars:displayColor")
        scalar = bool(specs) and not str(specs[0].typeName).endswith("[]")  # a single colour3f is read too
        c = np.array(v if scalar else v[0], dtype=np.float64).reshape(3)
        if not _finite(c):
            raise self.err("has a NaN or infinite colour", prim, "primvars:displayColor")
        return c

    def read_transform(self, prim: Usd.Prim) -> TransformKeys:
        x = UsdGeom.Xformable(prim)
        if not x:
            return TransformKeys()
        self.check_xform_ops(prim)
        ops = x.GetOrderedXformOps()
        found: dict[str, np.ndarray] = {}
        order = []
        T = UsdGeom.XformOp
        for op in ops:
            name = op.GetOpName()
            kind = op.GetOpType()
            suffix = op.SplitName()[2:] if len(op.SplitName()) > 2 else []
            if kind == T.TypeTranslate and suffix == ["pivot"]:
                continue  # the transform is always about the rest centroid
            if suffix:
                raise self.err(f"unsupported xformOp '{name}': use xformOp:translate, xformOp:rotateZ and "
                               "xformOp:scale", prim, name)
            if op.IsInverseOp():
                raise self.err(f"unsupported inverse xformOp '{name}'", prim, "xformOpOrder")
            if kind == T.TypeTranslate:
                role = "translate"
            elif kind in (T.TypeRotateZ, T.TypeRotateXYZ):
                role = "rotate"
            elif kind == T.TypeScale:
                role = "scale"
            else:
                raise self.err(f"unsupported xformOp '{name}': an element's animation is 2D; use "
                               "xformOp:translate, xformOp:rotateZ and xformOp:scale", prim, name)
            if role in found:
                raise self.err(f"more than one {role} xformOp", prim, name)
            attr = op.GetAttr()
            codes = self.sample_codes(attr, prim)
            samples = [(0.0, op.Get())] if codes is None else [(self.t_of(c), op.Get(c)) for c in codes]
            rows = []
            for t, v in samples:
                if v is None:
                    continue
                if role == "rotate":
                    if kind == T.TypeRotateXYZ:
                        v3 = np.array(v, dtype=np.float64)
                        if not _finite(v3):
                            raise self.err("has NaN or infinite values", prim, name)
                        if abs(v3[0]) > 1e-9 or abs(v3[1]) > 1e-9:
                            raise self.err("rotates about x or y; an element rotates about z only", prim, name)
                        v = v3[2]
                    rows.append([t, float(v)])
                else:
                    v3 = np.array(v, dtype=np.float64).reshape(3)
                    rows.append([t, v3[0], v3[1]])
            arr = np.array(rows, dtype=np.float64).reshape(-1, 2 if role == "rotate" else 3)
            if not _finite(arr):
                raise self.err("has NaN or infinite values", prim, name)
            self.check_magnitude(arr[:, 1:], prim, name)
            found[role] = arr
            order.append(role)
        rank = {"translate": 0, "rotate": 1, "scale": 2}
        if [rank[r] for r in order] != sorted(rank[r] for r in order):
            raise self.err(f"xformOps in order {order}; an element's ops must come as translate, rotate, scale",
                           prim, "xformOpOrder")
        tk = TransformKeys()
        for role, arr in found.items():
            setattr(tk, role, arr)
        return tk

    # -- guides -------------------------------------------------------------------

    def read_guide(self, prim: Usd.Prim, container: Container) -> Guide:
        from shapely.geometry import Point, Polygon

        element = self.read_element(prim)
        name = "apak:guide:targets"
        tv = self.typed_value(prim, name)
        targets = np.array(tv if tv is not None else [], dtype=np.float64).reshape(-1, 3)
        if len(targets) == 0:
            raise self.err("a guided element needs targets (x, y, t): at least one at t = 0 and one at t = 1",
                           prim, name)
        if not _finite(targets):
            raise self.err("has NaN or infinite values", prim, name)
        t = targets[:, 2]
        if abs(t[0]) > 1e-6:
            raise self.err(f"must start at t = 0, starts at t = {t[0]:g}", prim, name)
        if abs(t[-1] - 1) > 1e-6:
            raise self.err(f"must end at t = 1, ends at t = {t[-1]:g}", prim, name)
        if len(targets) < 2:
            raise self.err("needs at least two targets, at t = 0 and t = 1", prim, name)
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.argmax(d <= 0))
            raise self.err(f"t must be strictly increasing; target {k + 1} has t = {t[k + 1]:g} after "
                           f"t = {t[k]:g}", prim, name)
        targets[0, 2], targets[-1, 2] = 0.0, 1.0
        region = Polygon(container.outer, container.holes)
        tol = 1e-6 * max(float(np.ptp(container.outer, axis=0).max()), 1e-300)
        grown = region.buffer(tol)
        for k, (x, y, tt) in enumerate(targets):
            if not grown.covers(Point(x, y)):
                raise self.err(f"target {k} ({x:g}, {y:g}) at t = {tt:g} is outside the container "
                               f"{container.prim_path}", prim, name)

        def per_target(attr):
            v = self.typed_value(prim, attr)
            a = np.array(v if v is not None else [], dtype=np.float64).reshape(-1)
            if len(a) == 0:
                return None
            if len(a) != len(targets):
                raise self.err(f"has {len(a)} values for {len(targets)} targets; give one per target or none",
                               prim, attr)
            if not _finite(a):
                raise self.err("has NaN or infinite values", prim, attr)
            return a

        scales = per_target("apak:guide:scales")
        if scales is not None and np.any(scales <= 0):
            raise self.err("scales must be > 0", prim, "apak:guide:scales")
        orientations = per_target("apak:guide:orientations")
        return Guide(element=element, targets=targets, scales=scales, orientations=orientations, loop_to=None)

    def check_loops(self, prims: list[Usd.Prim], guides: list[Guide], options: Options) -> None:
        name = "apak:guide:loopTo"
        by_path = {p.GetPath(): g for p, g in zip(prims, guides)}
        partner_of: dict[str, str] = {}
        set_on = []
        for p, g in zip(prims, guides):
            for spec in self.specs(p, name):
                if not isinstance(spec, Sdf.RelationshipSpec):
                    raise self.err("must be a relationship (rel) to a guided element", p, name)
            rel = p.GetRelationship(name)
            targets = rel.GetTargets() if rel else []
            if not targets:
                continue
            if len(targets) > 1:
                raise self.err(f"has {len(targets)} targets; a guide loops to exactly one guided element", p, name)
            target = targets[0]
            partner = by_path.get(target)
            if partner is None:
                tp = self.stage.GetPrimAtPath(target)
                what = ("does not exist" if not tp else
                        f"is not a guided element (needs {ELEMENT_API} and {GUIDE_API})")
                raise self.err(f"target {target} {what}", p, name)
            if partner.name in partner_of:
                raise self.err(
                    f"loops to {partner.name}, as {partner_of[partner.name]} does; loops must be one-to-one",
                    p, name)
            partner_of[partner.name] = g.name
            g.loop_to = partner.name
            set_on.append(g)
        if options.loop and set_on and len(set_on) != len(guides):
            for p, g in zip(prims, guides):
                if g.loop_to is None:
                    raise self.err(
                        "has no loopTo while other guides do: with the loop option, set loopTo on every guide "
                        "(to itself to loop alone) so the loops form a permutation",
                        p, name)


# --------------------------------------------------------------------------- summary


def _n(k: int, word: str) -> str:
    return f"{k} {word}{'' if k == 1 else 's'}"


def summarize(scene: Scene) -> str:
    """A few lines describing a loaded scene, for `apak validate`."""
    from shapely.geometry import Polygon

    c = scene.container
    area = Polygon(c.outer, c.holes).area
    lines = [f"scene {scene.path or '(in memory)'}"]
    lines.append(f"  container {c.prim_path}: {len(c.outer)} outline points, {_n(len(c.holes), 'hole')}, "
                 f"area {area:.6g}"
                 + (f", traced from {c.mask_asset}" if c.mask_asset else "")
                 + (f", orientation field {c.orientation_field}"
                    + (f" ({c.orientation_grid.shape[0]} x {c.orientation_grid.shape[1]} grid)"
                       if c.orientation_grid is not None else "")
                    if c.orientation_field != "none" else ""))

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
        return (f"{e.name}: {_n(len(e.paths), 'path')}, {_n(n_loops, 'loop')}, {n_pts} points"
                + (f", animated ({', '.join(anim)})" if anim else ", static"))

    lines.append(f"  library: {_n(len(scene.library), 'element')}")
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
    changed = [(snake_to_camel(f.name), getattr(scene.options, f.name)) for f in fields(Options)
               if getattr(scene.options, f.name) != getattr(defaults, f.name)]
    if changed:
        lines.append("  options (non-default): " + ", ".join(f"{k}={v}" for k, v in changed))
    else:
        lines.append("  options: all defaults")
    return "\n".join(lines)
