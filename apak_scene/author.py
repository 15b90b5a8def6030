"""Write a `Scene` to a USD stage, and a small builder API for Python users.

`write_scene(scene, path)` writes a .usda/.usdc stage that `load` reads back
equal (outlines and targets at float32 precision, the USD types of points and
targets; times and transforms in double). `write_library(elements, path)`
writes an element library that scenes bring in by `references`
(`write_scene(..., library_file=...)`). Files are written atomically: to a
temporary file in the same folder, loaded back to check them, then renamed
into place; on any error no file is left behind.

Layout written (see load.py for what is read):

    /Scene                  Xform, default prim, ApakSceneAPI (non-default options only)
    /Scene/Container        BasisCurves, ApakContainerAPI (outer loop, then holes; orientation field;
                            an animated container's keys as time samples on its points)
    /Scene/Library/<name>   Xform, ApakElementAPI; children BasisCurves, one per VectorPath
    /Scene/Guides/<name>    Xform, ApakElementAPI + ApakGuideAPI (apak:guide:targets, or with
                            guides_as="xform" time samples on its xformOp:translate)
    /_ElementDefaults       class prim holding values every inline element shares

Keyframe time t is stored at time code t * time_codes (startTimeCode 0,
endTimeCode time_codes); a key at t = 0 that is the only key is a default value.

Stage metadata: upAxis "Z" (the artwork lies in the xy ground plane), metersPerUnit the
scene's (0.01 unless it says otherwise) and timeCodesPerSecond the scene's own rate, or its
frames per second when it has none (built in memory, or loaded from a stage without one), or
the rate of the library it references.
The loader defaults frames and frames per second from the time range and that rate
(load/options.py), so `apak:option:frames` and `framesPerSecond` are written only where
they differ from what the stage gives.
"""

from __future__ import annotations

import copy
import os
import uuid
from dataclasses import fields, replace

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdGeom, Vt

from .errors import SceneError
from .load import (
    CONTAINER_API,
    ELEMENT_API,
    GUIDE_API,
    SCENE_API,
    frames_of_time_range,
    load,
    load_stage,
    option_attributes,
)
from .names import unique_name
from .polygon import area_centroid, signed_area
from .scene import Container, Element, Guide, Options, PathKey, Scene, TransformKeys, VectorPath

DEFAULT_TIME_CODES = 100.0
# How write_scene authors a guide's path: the apak:guide:targets array, or the DCC way, as time
# samples on the guide prim's xformOp:translate that a timeline plays (load/guide.py reads both).
GUIDES_AS = ("targets", "xform")
DEFAULT_METERS_PER_UNIT = 0.01  # USD's own fallback, centimetres

# Element fields <-> ApakElementAPI attributes.
ELEMENT_ATTRS = {
    "offset": "apak:element:offset",
    "weight": "apak:element:weight",
    "orientation": "apak:element:orientation",
    "preferred_angle": "apak:element:preferredAngle",
    "torsion": "apak:element:torsion",
    "secondary": "apak:element:secondary",
}
_ELEMENT_DEFAULTS = {f.name: f.default for f in fields(Element) if f.name in ELEMENT_ATTRS}

SCENE_ROOT = "/Scene"
CLASS_PATH = "/_ElementDefaults"
LIBRARY_ROOT = "/Library"
LIBRARY_CLASS_PATH = "/_LibraryElementDefaults"


# --------------------------------------------------------------------------- helpers


def _valid_name(name: str, used: set[str], fallback: str = "element") -> str:
    return unique_name(Tf.MakeValidIdentifier(name or fallback), used)


def _points3(loops: list[np.ndarray]) -> Vt.Vec3fArray:
    a = np.vstack([np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in loops])
    return Vt.Vec3fArray.FromNumpy(np.column_stack([a, np.zeros(len(a))]).astype(np.float32))


def _code(t: float, time_codes: float) -> float:
    return float(t) * time_codes


def _author_curves(
    stage: Usd.Stage, path: str, keys: list[tuple[float, list[np.ndarray]]], color, time_codes: float
) -> UsdGeom.BasisCurves:
    curves = UsdGeom.BasisCurves.Define(stage, path)
    curves.CreateTypeAttr(UsdGeom.Tokens.linear)
    curves.CreateWrapAttr(UsdGeom.Tokens.periodic)
    rest = keys[0][1]
    curves.CreateCurveVertexCountsAttr(Vt.IntArray([len(lp) for lp in rest]))
    pts = curves.CreatePointsAttr()
    allpts = np.vstack([np.vstack(loops) for _, loops in keys])
    if len(keys) == 1 and keys[0][0] == 0.0:
        pts.Set(_points3(rest))
    else:
        for t, loops in keys:
            pts.Set(_points3(loops), Usd.TimeCode(_code(t, time_codes)))
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    size = float(max(hi - lo)) or 1.0
    width = 0.004 * size
    curves.CreateWidthsAttr(Vt.FloatArray([width]))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    curves.CreateExtentAttr(
        Vt.Vec3fArray([(lo[0] - width, lo[1] - width, -width), (hi[0] + width, hi[1] + width, width)])
    )
    if color is not None:
        curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(
            Vt.Vec3fArray([tuple(float(c) for c in np.asarray(color).reshape(3))])
        )
    return curves


def rest_centroid(element: Element) -> np.ndarray:
    """Area-weighted centroid of an element's rest loops (the pivot of its transform)."""
    return area_centroid(lp for p in element.paths for lp in p.rest_loops)


def _set_op(op: UsdGeom.XformOp, rows: np.ndarray, time_codes: float, make) -> None:
    if len(rows) == 1 and rows[0, 0] == 0.0:
        op.Set(make(rows[0]))
        return
    for r in rows:
        op.Set(make(r), Usd.TimeCode(_code(r[0], time_codes)))


def _author_transform(prim: Usd.Prim, element: Element, time_codes: float) -> None:
    tk = element.transform
    if len(tk.translate) == 0 and len(tk.rotate) == 0 and len(tk.scale) == 0:
        return
    x = UsdGeom.Xformable(prim)
    P = UsdGeom.XformOp.PrecisionDouble
    if len(tk.translate):
        op = x.AddTranslateOp(P)
        _set_op(op, np.asarray(tk.translate, float), time_codes, lambda r: (float(r[1]), float(r[2]), 0.0))
    pivot = None
    if len(tk.rotate) or len(tk.scale):
        # DCC apps then show the motion the solver uses: about the rest centroid.
        c = rest_centroid(element)
        pivot = x.AddTranslateOp(P, "pivot")
        pivot.Set((float(c[0]), float(c[1]), 0.0))
    if len(tk.rotate):
        op = x.AddRotateZOp(P)
        _set_op(op, np.asarray(tk.rotate, float), time_codes, lambda r: float(r[1]))
    if len(tk.scale):
        op = x.AddScaleOp(P)
        _set_op(op, np.asarray(tk.scale, float), time_codes, lambda r: (float(r[1]), float(r[2]), 1.0))
    if pivot is not None:
        x.AddTranslateOp(P, "pivot", isInverseOp=True)


def _element_values(e: Element) -> dict:
    return {f: getattr(e, f) for f in ELEMENT_ATTRS}


def _shared_values(elements: list[Element]) -> dict:
    """Element attributes every element shares with a non-default value: what a class prim holds."""
    if len(elements) < 2:
        return {}
    out = {}
    for f in ELEMENT_ATTRS:
        vals = {getattr(e, f) for e in elements}
        if len(vals) == 1:
            v = vals.pop()
            if v != _ELEMENT_DEFAULTS[f]:
                out[f] = v
    return out


def _set_element_attrs(prim: Usd.Prim, values: dict, baseline: dict) -> None:
    for f, v in values.items():
        if f in baseline and baseline[f] == v:
            continue
        attr = prim.GetAttribute(ELEMENT_ATTRS[f])
        if f in ("torsion", "secondary"):
            attr.Set(bool(v))
        elif f == "orientation":
            attr.Set(str(v))
        else:
            attr.Set(float(v))


def _author_element(
    stage: Usd.Stage,
    path: str,
    e: Element,
    time_codes: float,
    *,
    inherit: str | None = None,
    baseline: dict | None = None,
    reference: tuple[str, str] | None = None,
) -> Usd.Prim:
    prim = UsdGeom.Xform.Define(stage, path).GetPrim()
    if reference is not None:
        prim.GetReferences().AddReference(reference[0], reference[1])
    if inherit:
        prim.GetInherits().AddInherit(inherit)
    prim.ApplyAPI(ELEMENT_API)
    if reference is not None:
        # The library's own values may differ; the scene's are authoritative.
        _set_element_attrs(prim, _element_values(e), {})
        return prim
    _set_element_attrs(prim, _element_values(e), baseline if baseline is not None else _ELEMENT_DEFAULTS)
    used: set[str] = set()
    for vp in e.paths:
        name = _valid_name(vp.name, used, "path")
        _author_curves(stage, f"{path}/{name}", [(k.t, k.loops) for k in vp.keys], vp.color, time_codes)
    _author_transform(prim, e, time_codes)
    return prim


def _author_class(stage: Usd.Stage, path: str, shared: dict) -> None:
    cls = stage.CreateClassPrim(path)
    cls.ApplyAPI(ELEMENT_API)
    _set_element_attrs(cls, shared, {})


def _set_stage_metadata(
    stage: Usd.Stage, time_codes: float, time_codes_per_second: float, meters_per_unit: float
) -> None:
    stage.SetStartTimeCode(0.0)
    stage.SetEndTimeCode(float(time_codes))
    stage.SetTimeCodesPerSecond(float(time_codes_per_second))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))


def scene_rate(scene: Scene) -> float:
    """The timeCodesPerSecond a written scene says: its stage's, else its frames per second."""
    if "timeCodesPerSecond" in scene.authored_metadata:
        return float(scene.time_codes_per_second)
    return float(scene.options.frames_per_second)


def _library_layer(stage: Usd.Stage, library_file: str) -> Sdf.Layer:
    layer = Sdf.Layer.FindOrOpen(
        library_file
        if os.path.isabs(library_file)
        else Sdf.ComputeAssetPathRelativeToLayer(stage.GetRootLayer(), library_file)
    )
    if layer is None:
        raise SceneError("library file not found", file=library_file)
    return layer


def _names(scene: Scene) -> tuple[dict[int, str], dict[int, str]]:
    used: set[str] = set()
    lib = {id(e): _valid_name(e.name, used) for e in scene.library}
    gd = {id(g): _valid_name(g.name, used) for g in scene.guides}
    return lib, gd


def author_stage(
    scene: Scene,
    stage: Usd.Stage,
    *,
    time_codes: float = DEFAULT_TIME_CODES,
    library_file: str | None = None,
    guides_as: str = "targets",
) -> None:
    """Author `scene` into an empty stage (on disk or in memory).

    library_file: an asset path (relative to the stage's file, or absolute) of a
    library written by write_library; library elements whose names it holds are
    written as references to it rather than inline. guides_as: one of GUIDES_AS."""
    if guides_as not in GUIDES_AS:
        raise SceneError(f"guides_as must be one of {', '.join(GUIDES_AS)}, got {guides_as!r}")
    library = _library_layer(stage, library_file) if library_file else None
    # A scene says the rate of the library it references: USD rescales the time samples of a
    # reference whose layer says another rate (USD's 24 where it says none), its animation with them.
    rate = float(library.timeCodesPerSecond) if library is not None else scene_rate(scene)
    _set_stage_metadata(stage, time_codes, rate, scene.meters_per_unit)
    root = UsdGeom.Xform.Define(stage, SCENE_ROOT).GetPrim()
    stage.SetDefaultPrim(root)
    stage.GetRootLayer().documentation = "AnimationPak scene (apak_scene.write_scene)"
    root.ApplyAPI(SCENE_API)
    # What a load gives for an unauthored option: the schema fallback, or for frames and frame
    # rate what the stage's time range and rate give.
    unauthored = {f.name: f.default for f in fields(Options)}
    unauthored.update(frames=frames_of_time_range(0.0, time_codes), frames_per_second=rate)
    for attr, fname in option_attributes().items():
        v = getattr(scene.options, fname)
        if v != unauthored[fname]:
            if isinstance(v, bool):
                v = bool(v)
            elif isinstance(v, int):
                v = int(v)
            elif isinstance(v, float):
                v = float(v)
            root.GetAttribute(attr).Set(v)

    c = scene.container
    _author_curves(stage, f"{SCENE_ROOT}/Container", _container_samples(c), (0.85, 0.85, 0.85), time_codes)
    cprim = stage.GetPrimAtPath(f"{SCENE_ROOT}/Container")
    cprim.ApplyAPI(CONTAINER_API)
    if c.mask_asset:
        cprim.GetAttribute("apak:container:mask").Set(Sdf.AssetPath(c.mask_asset))
    _author_orientation_field(cprim, c)

    lib_names, guide_names = _names(scene)
    in_library: set[str] = set()
    if library is not None:
        in_library = {
            p.name
            for p in (library.GetPrimAtPath(LIBRARY_ROOT).nameChildren if library.GetPrimAtPath(LIBRARY_ROOT) else [])
        }
    inline = [e for e in scene.library if lib_names[id(e)] not in in_library] + [g.element for g in scene.guides]
    shared = _shared_values(inline)
    if inline:
        _author_class(stage, CLASS_PATH, shared)
    baseline = dict(_ELEMENT_DEFAULTS, **shared)

    if scene.library:
        UsdGeom.Scope.Define(stage, f"{SCENE_ROOT}/Library")
    for e in scene.library:
        name = lib_names[id(e)]
        path = f"{SCENE_ROOT}/Library/{name}"
        if name in in_library:
            _author_element(stage, path, e, time_codes, reference=(library_file, f"{LIBRARY_ROOT}/{name}"))
        else:
            _author_element(stage, path, e, time_codes, inherit=CLASS_PATH, baseline=baseline)

    if scene.guides:
        UsdGeom.Scope.Define(stage, f"{SCENE_ROOT}/Guides")
    by_name = {g.name: guide_names[id(g)] for g in scene.guides}
    for g in scene.guides:
        path = f"{SCENE_ROOT}/Guides/{guide_names[id(g)]}"
        tg = np.asarray(g.targets, dtype=np.float64).reshape(-1, 3)
        element = _guide_element(g.element, tg, path, guides_as)
        prim = _author_element(stage, path, element, time_codes, inherit=CLASS_PATH, baseline=baseline)
        prim.ApplyAPI(GUIDE_API)
        if guides_as == "targets":
            prim.GetAttribute("apak:guide:targets").Set(Vt.Vec3fArray.FromNumpy(tg.astype(np.float32)))
        if g.scales is not None and len(g.scales):
            prim.GetAttribute("apak:guide:scales").Set(Vt.FloatArray([float(s) for s in g.scales]))
        if g.orientations is not None and len(g.orientations):
            prim.GetAttribute("apak:guide:orientations").Set(Vt.FloatArray([float(s) for s in g.orientations]))
        if g.loop_to:
            if g.loop_to not in by_name:
                raise SceneError(
                    f"loop_to '{g.loop_to}' is not a guide of the scene", prim=path, attribute="apak:guide:loopTo"
                )
            prim.CreateRelationship("apak:guide:loopTo").SetTargets(
                [Sdf.Path(f"{SCENE_ROOT}/Guides/{by_name[g.loop_to]}")]
            )


def _guide_element(e: Element, targets: np.ndarray, path: str, guides_as: str) -> Element:
    """The element a guide prim is authored from: with guides_as "xform", its targets as its
    translate keys (t, x, y), which the loader reads back as its path."""
    own = np.asarray(e.transform.translate, dtype=np.float64).reshape(-1, 3)
    keyed = len(own) > 1 or (len(own) == 1 and own[0, 0] != 0.0)
    # The loader takes a guide's translate keys as its path, so it can hold no translate of its own.
    if keyed or (guides_as == "xform" and np.any(own[:, 1:] != 0.0)):
        raise SceneError(
            "a guided element cannot have a translate animation of its own: a guide's "
            "xformOp:translate keys are its path",
            prim=path,
            attribute="xformOp:translate",
        )
    if guides_as != "xform":
        return e
    keys = np.column_stack([targets[:, 2], targets[:, 0], targets[:, 1]])
    return replace(e, transform=replace(e.transform, translate=keys))


def _container_samples(c: Container) -> list[tuple[float, list[np.ndarray]]]:
    """(t, [outer, *holes]) to author on the container's points: its shape at t = 0 when static,
    else its keys with both ends held (ContainerKeys.usd_samples)."""
    if c.keys is None:
        return [(0.0, [c.outer, *c.holes])]
    return c.keys.usd_samples(hold_ends=True)


def _author_orientation_field(prim: Usd.Prim, c: Container) -> None:
    """apak:container:orientationField, and the grid (row-major float2[] plus its size) when there is one."""
    if c.orientation_field != "none":
        prim.GetAttribute("apak:container:orientationField").Set(str(c.orientation_field))
    if c.orientation_grid is not None and np.size(c.orientation_grid):
        g = np.asarray(c.orientation_grid, dtype=np.float64)
        if g.ndim != 3 or g.shape[2] != 2:
            raise SceneError(
                f"orientation_grid must be a (rows, cols, 2) array, got shape {g.shape}",
                prim=str(prim.GetPath()),
                attribute="apak:container:orientationGrid",
            )
        prim.GetAttribute("apak:container:orientationGrid").Set(
            Vt.Vec2fArray.FromNumpy(g.reshape(-1, 2).astype(np.float32))
        )
        prim.GetAttribute("apak:container:orientationGridSize").Set(Gf.Vec2i(int(g.shape[0]), int(g.shape[1])))


def _atomic_export(path: str, fill, check=None) -> str:
    """Create a stage at a temporary path beside `path`, fill it, save, check, rename."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    stem, ext = os.path.splitext(os.path.basename(path))
    if ext.lower() not in (".usda", ".usdc", ".usd"):
        raise SceneError("output must be a .usda, .usdc or .usd file", file=path)
    if not os.path.isdir(folder):
        raise SceneError("output folder does not exist", file=path)
    tmp = os.path.join(folder, f".{stem}.{uuid.uuid4().hex[:8]}.tmp{ext}")
    try:
        stage = Usd.Stage.CreateNew(tmp)
        fill(stage)
        stage.GetRootLayer().Save()
        del stage
        if check is not None:
            check(tmp)
        os.replace(tmp, path)
    except SceneError as e:
        _remove(tmp)
        raise SceneError(e.message, path, e.prim, e.attribute) from None
    except Tf.ErrorException as e:
        _remove(tmp)
        raise SceneError(f"could not write: {' '.join(str(e).split())[:300]}", file=path) from None
    except BaseException:
        _remove(tmp)
        raise
    # A stale copy of the layer in USD's registry would shadow the new file.
    layer = Sdf.Layer.Find(os.path.abspath(path))
    if layer is not None and not layer.dirty:
        layer.Reload(force=True)
    return path


def _remove(p: str) -> None:
    try:
        os.remove(p)
    except OSError:
        pass


def write_scene(
    scene: Scene,
    path,
    *,
    time_codes: float = DEFAULT_TIME_CODES,
    library_file: str | None = None,
    validate: bool = True,
    guides_as: str = "targets",
) -> str:
    """Write `scene` to `path` (.usda or .usdc) atomically; returns the path.

    library_file: path of a library written by `write_library`, relative to
    `path`'s folder or absolute; library elements with a matching name are
    written as references into it. validate: load the written file back (with
    every check of `load`) before it replaces `path`. guides_as: "targets" writes
    each guide's path as apak:guide:targets, "xform" as time samples on the guide
    prim's xformOp:translate, which usdview or Houdini play in their timeline."""
    if time_codes <= 0:
        raise SceneError("time_codes must be > 0", file=os.fspath(path))
    return _atomic_export(
        path,
        lambda stage: author_stage(scene, stage, time_codes=time_codes, library_file=library_file, guides_as=guides_as),
        load if validate else None,
    )


def write_library(
    elements: list[Element],
    path,
    *,
    time_codes: float = DEFAULT_TIME_CODES,
    time_codes_per_second: float = Options.frames_per_second,
    meters_per_unit: float = DEFAULT_METERS_PER_UNIT,
) -> str:
    """Write an element library: /Library/<name> elements inheriting /_LibraryElementDefaults.

    time_codes_per_second should be the rate of the scenes that reference it: USD rescales the
    time samples of a reference whose layer says another rate, and the animation with them."""

    def fill(stage):
        _set_stage_metadata(stage, time_codes, time_codes_per_second, meters_per_unit)
        root = UsdGeom.Scope.Define(stage, LIBRARY_ROOT).GetPrim()
        stage.SetDefaultPrim(root)
        stage.GetRootLayer().documentation = "AnimationPak element library (apak_scene.write_library)"
        shared = _shared_values(elements)
        _author_class(stage, LIBRARY_CLASS_PATH, shared)
        baseline = dict(_ELEMENT_DEFAULTS, **shared)
        used: set[str] = set()
        for e in elements:
            name = _valid_name(e.name, used)
            _author_element(
                stage, f"{LIBRARY_ROOT}/{name}", e, time_codes, inherit=LIBRARY_CLASS_PATH, baseline=baseline
            )

    return _atomic_export(path, fill)


def validate_scene(scene: Scene) -> Scene:
    """Run every check of `load` on an in-memory scene; returns the scene as loaded."""
    stage = Usd.Stage.CreateInMemory()
    author_stage(scene, stage)
    return load_stage(stage, file=scene.path or "<in memory>")


# --------------------------------------------------------------------------- builder


def _as_paths(paths) -> list[VectorPath]:
    """VectorPaths from: VectorPath objects, (loops, colour) pairs, loops, or one (N, 2) array."""
    if isinstance(paths, np.ndarray) and paths.ndim == 2:
        paths = [paths]
    out = []
    loose = []
    for item in paths:
        if isinstance(item, VectorPath):
            out.append(copy.deepcopy(item))
        elif isinstance(item, tuple) and len(item) == 2 and not isinstance(item[0], (int, float)):
            loops, color = item
            if isinstance(loops, np.ndarray) and loops.ndim == 2:
                loops = [loops]
            out.append(
                VectorPath(
                    name=f"path{len(out)}",
                    prim_path="",
                    color=np.asarray(color, dtype=np.float64).reshape(3),
                    keys=[PathKey(0.0, [np.asarray(lp, dtype=np.float64) for lp in loops])],
                )
            )
        else:
            loose.append(np.asarray(item, dtype=np.float64).reshape(-1, 2))
    if loose:
        out.append(
            VectorPath(
                name=f"path{len(out)}", prim_path="", color=np.array([0.5, 0.5, 0.5]), keys=[PathKey(0.0, loose)]
            )
        )
    return out


def _oriented(loop, ccw: bool) -> np.ndarray:
    a = np.asarray(loop, dtype=np.float64).reshape(-1, 2)
    if (signed_area(a) > 0) != ccw:
        a = a[::-1]
    return np.ascontiguousarray(a)


class SceneBuilder:
    """Build a Scene in Python.

        b = SceneBuilder(artwork.circle_container(250).outer)
        b.add_element(artwork.fish("fish"))
        b.add_element("blob", [blob_loop], weight=2)
        b.add_guide("fish", targets=[(0, 100, 0), (0, -100, 1)], name="lead")
        b.set_options(element_count=20, slices=40)
        b.save("scene.usda")

    meters_per_unit: the scene's linear unit in meters (0.01, centimetres, by default), which
    the stage and the packed stage say as metersPerUnit.
    """

    def __init__(
        self,
        container_outer,
        holes=(),
        *,
        mask_asset: str | None = None,
        meters_per_unit: float = DEFAULT_METERS_PER_UNIT,
    ):
        self.meters_per_unit = float(meters_per_unit)
        self.container = Container(
            prim_path="",
            outer=_oriented(container_outer, True),
            holes=[_oriented(h, False) for h in holes],
            mask_asset=mask_asset,
        )
        self.library: list[Element] = []
        self.guides: list[Guide] = []
        self.options = Options()

    @classmethod
    def from_container(cls, container: Container) -> SceneBuilder:
        """A builder over `container`: its holes, mask, orientation field and animation keys."""
        b = cls(container.outer, container.holes, mask_asset=container.mask_asset)
        b.set_orientation_field(container.orientation_field, container.orientation_grid)
        b.container.keys = copy.deepcopy(container.keys)
        return b

    def set_orientation_field(self, field: str, grid=None) -> SceneBuilder:
        """The container's orientation field: "none", "radial", "tangential", or "grid" with a
        (rows, cols, 2) array of direction vectors over the outer loop's bounding box (row 0 at min y)."""
        self.container.orientation_field = field
        self.container.orientation_grid = None if grid is None else np.asarray(grid, dtype=np.float64).copy()
        return self

    def add_element(self, name, paths=None, *, transform: TransformKeys | None = None, **attrs) -> Element:
        """Add a library element: an Element, or a name with its paths (see `_as_paths`).

        attrs: offset, weight, orientation, preferred_angle, torsion, secondary."""
        if isinstance(name, Element):
            e = copy.deepcopy(name)
            if attrs:
                e = replace(e, **attrs)
        else:
            if paths is None:
                raise TypeError("add_element(name, paths): paths are required when name is a string")
            e = Element(
                name=name,
                prim_path="",
                paths=_as_paths(paths),
                transform=copy.deepcopy(transform) if transform is not None else TransformKeys(),
                **attrs,
            )
        self.library.append(e)
        return e

    def add_lottie(self, path, *, loop_close: bool = False, flatten: bool = False, **attrs) -> Element:
        """Add a library element read from a Lottie file (.json or .lottie; `apak_scene.lottie.read_lottie`).

        loop_close: blend the last 10 % of an animation that does not end where it starts into its
        start; flatten: bake what rlottie renders instead of mapping the shapes. attrs: as add_element."""
        from .lottie import read_lottie

        return self.add_element(read_lottie(path, loop_close=loop_close, flatten=flatten), **attrs)

    def add_guide(
        self,
        element,
        targets,
        *,
        name: str | None = None,
        scales=None,
        orientations=None,
        loop_to: str | None = None,
        **attrs,
    ) -> Guide:
        """Add a guided instance of `element` (an Element, or the name of a library element added before).

        targets: (n, 3) rows of x, y, t with t from 0 to 1. `save(path, guides_as="xform")` writes
        them as time samples on the guide prim's xformOp:translate, to scrub in a DCC timeline."""
        if isinstance(element, str):
            found = [e for e in self.library if e.name == element]
            if not found:
                raise KeyError(f"no library element named {element!r}")
            element = found[0]
        e = copy.deepcopy(element)
        if name is not None:
            e.name = name
        if attrs:
            e = replace(e, **attrs)
        g = Guide(
            element=e,
            targets=np.asarray(targets, dtype=np.float64).reshape(-1, 3),
            scales=None if scales is None else np.asarray(scales, dtype=np.float64).reshape(-1),
            orientations=None if orientations is None else np.asarray(orientations, dtype=np.float64).reshape(-1),
            loop_to=loop_to,
        )
        self.guides.append(g)
        return g

    def set_options(self, **kw) -> SceneBuilder:
        """Set options by Options field name (snake_case): slices=40, k_repulsion=8, ..."""
        known = {f.name for f in fields(Options)}
        unknown = sorted(set(kw) - known)
        if unknown:
            raise TypeError(f"unknown option(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        self.options = replace(self.options, **kw)
        return self

    def build(self, validate: bool = True) -> Scene:
        """The Scene; with validate, every check of `load` runs first (SceneError on a bad scene)."""
        scene = Scene(
            path="",
            container=copy.deepcopy(self.container),
            library=copy.deepcopy(self.library),
            guides=copy.deepcopy(self.guides),
            options=copy.deepcopy(self.options),
            settings_prim=SCENE_ROOT,
            start_time_code=0.0,
            end_time_code=DEFAULT_TIME_CODES,
            meters_per_unit=self.meters_per_unit,
        )
        if validate:
            validate_scene(scene)
        return scene

    def save(self, path, **kw) -> str:
        """Write the scene (see `write_scene` for keywords); returns the path."""
        return write_scene(self.build(validate=False), path, **kw)
