"""The packed stage: a finished packing written to USD as time samples, read back, and validated.

Layout (the packed-stage contract of DESIGN.md, plus the `Paths` prims):

    /Packing                                 Xform, default prim; provenance in customData
    /Packing/Container                       BasisCurves, linear, periodic: outer outline, then holes; static
    /Packing/Elements/<name>                 Xform; customData elementName, sourcePrim, guided
    /Packing/Elements/<name>/Outline         BasisCurves, linear, periodic: silhouette, then holes; points per frame
    /Packing/Elements/<name>/Fill            Mesh of triangles, fixed topology, per-face displayColor; points per frame
    /Packing/Elements/<name>/Paths/<path>    BasisCurves per vector path (paint order), constant displayColor,
                                             points per frame; purpose "guide" (data for our own redraw)
    /Packing/Spacetime                       Xform; customData timeScale
    /Packing/Spacetime/<name>                Mesh of the envelope in (x, y, t * timeScale), static, purpose "guide";
                                             its points are the slices, slice after slice, verticesPerSlice
                                             each, the first boundaryCount of a slice its outer boundary in
                                             order; customData sliceTriangles (int[], 3 per triangle, into
                                             one slice's vertices) is the slice triangulation, absent in
                                             stages written before it was kept

Time codes run 0 … frames-1, one per frame, with framesPerSecond = timeCodesPerSecond = the
playback rate, so a DCC app plays one frame per time code.

The artwork is flat, in the xy plane at z = 0, in the scene's own units. The stage says
upAxis = "Z": xy is then the ground plane, and the top view of a Z-up app (Blender, and Houdini
or usdview told to use Z-up) shows the artwork as authored, x to the right and y up, never
mirrored; Blender imports it without an axis conversion. The spacetime guide meshes stack time
up the z axis, the usual picture of a spacetime envelope. Y-up apps that ignore upAxis show the
same artwork, face on, in their front view.

Curves carry a constant width of 1/500 of the container's larger side, because renderers
otherwise draw unwidthed curves one scene unit wide, which is a hairline or a blob depending
on the scene's units.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import PurePath

import numpy as np

# apak_scene first: importing it registers the Apak schema, which must happen before USD's
# schema registry is first used.
from apak_scene.atomic import atomic_path  # isort: skip
from apak_scene.errors import SceneError  # isort: skip
from pxr import Sdf, Tf, Usd, UsdGeom, Vt  # isort: skip

from solver.frames import ContainerShape, ElementFrame, Frame, PathFrame, frame_times, frames_from_packing
from solver.packing import BoundFill, BoundPoints, PackedElement, Packing

ROOT = "/Packing"
CONTAINER = "/Packing/Container"
ELEMENTS = "/Packing/Elements"
SPACETIME = "/Packing/Spacetime"

UP_AXIS = UsdGeom.Tokens.z
DEFAULT_METERS_PER_UNIT = 0.01  # USD's own fallback (centimetres), used when the scene names none
CURVE_WIDTH_FRACTION = 1.0 / 500.0
USD_EXTENSIONS = (".usda", ".usdc", ".usd")

_CONTAINER_COLOR = (0.15, 0.15, 0.15)
_OUTLINE_COLOR = (0.05, 0.05, 0.05)
_FALLBACK_COLOR = (0.5, 0.5, 0.5)


# --------------------------------------------------------------------------------------------
# writing


def write_packed_stage(
    packing: Packing,
    path,
    frames: list[Frame] | None = None,
    frames_per_second=None,
    metrics: dict | None = None,
    *,
    meters_per_unit: float | None = None,
) -> str:
    """Write `packing` as a packed stage at `path` (.usda, .usdc or .usd); return the absolute path.

    `frames` defaults to `frames_from_packing(packing)`; `frames_per_second` to the packing's;
    `meters_per_unit` to `packing.options["metersPerUnit"]`, else 0.01. The file appears
    whole or not at all: the stage goes to a temporary file beside the target, which is then
    renamed over it, so a failure leaves any earlier file as it was.
    """
    target = os.path.abspath(os.fspath(path))
    folder, base = os.path.split(target)
    ext = os.path.splitext(base)[1].lower()
    if ext not in USD_EXTENSIONS:
        raise SceneError(f"cannot write a stage with extension {ext or '(none)'!r}: use .usda, .usdc or .usd", file=target)
    if not os.path.isdir(folder):
        raise SceneError(f"output folder {folder} does not exist", file=target)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SceneError(f"output folder {folder} is not writable", file=target)
    if os.path.isdir(target):
        raise SceneError("the output path is a folder", file=target)

    fps = packing.frames_per_second if frames_per_second is None else frames_per_second
    try:
        fps = float(fps)
    except (TypeError, ValueError):
        raise SceneError(f"frames per second must be a number, not {fps!r}", file=target) from None
    if not (math.isfinite(fps) and fps > 0.0):
        raise SceneError(f"frames per second must be positive, not {fps}", file=target)
    mpu = meters_per_unit if meters_per_unit is not None else packing.options.get("metersPerUnit", DEFAULT_METERS_PER_UNIT)
    try:
        mpu = float(mpu)
    except (TypeError, ValueError):
        raise SceneError(f"metersPerUnit must be a number, not {mpu!r}", file=target) from None
    if not (math.isfinite(mpu) and mpu > 0.0):
        raise SceneError(f"metersPerUnit must be positive, not {mpu}", file=target)

    if frames is None:
        frames = frames_from_packing(packing)
    frames = list(frames)
    try:
        _check_frames(packing, frames)
    except SceneError as err:
        raise err.with_file(target) from None

    stage = _build_stage(packing, frames, fps, mpu, metrics)
    _export_atomically(stage.GetRootLayer(), target)
    return target


def _check_frames(packing: Packing, frames: list[Frame]) -> None:
    """The frames must be cuts of this packing with one topology throughout, as the stage fixes it."""
    if not frames:
        raise SceneError("there are no frames to write")
    names = [e.name for e in packing.elements]
    first = frames[0]
    for i, frame in enumerate(frames):
        got = [e.name for e in frame.elements]
        if got != names:
            raise SceneError(f"frame {i} has elements {got}, the packing has {names}")
        for e, e0 in zip(frame.elements, first.elements):
            where = f"frame {i}, element {e.name!r}"
            if [len(s) for s in e.silhouette] != [len(s) for s in e0.silhouette]:
                raise SceneError(f"{where}: silhouette loops differ from frame 0")
            if len(e.paths) != len(e0.paths) or any(
                [len(lp) for lp in p.loops] != [len(lp) for lp in p0.loops] for p, p0 in zip(e.paths, e0.paths)
            ):
                raise SceneError(f"{where}: path loops differ from frame 0")
            if len(e.fill_points) != len(e0.fill_points) or not np.array_equal(e.fill_faces, e0.fill_faces):
                raise SceneError(f"{where}: fill topology differs from frame 0")
            faces = np.asarray(e.fill_faces)
            if faces.size and (faces.ndim != 2 or faces.shape[1] != 3):
                raise SceneError(f"{where}: fill faces must be (F, 3), not {faces.shape}")
            if faces.size and (faces.min() < 0 or faces.max() >= len(e.fill_points)):
                raise SceneError(f"{where}: fill faces index outside the {len(e.fill_points)} fill points")
            if len(np.asarray(e.fill_colors).reshape(-1, 3)) != len(faces.reshape(-1, 3)):
                raise SceneError(f"{where}: {len(e.fill_colors)} fill colours for {len(faces)} faces")


def _build_stage(packing: Packing, frames: list[Frame], fps: float, mpu: float, metrics: dict | None) -> Usd.Stage:
    stage = Usd.Stage.CreateInMemory("packed.usda")
    count = len(frames)
    UsdGeom.SetStageUpAxis(stage, UP_AXIS)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    stage.SetStartTimeCode(0.0)
    stage.SetEndTimeCode(float(count - 1))
    stage.SetFramesPerSecond(fps)
    stage.SetTimeCodesPerSecond(fps)
    stage.GetRootLayer().documentation = (
        "AnimationPak packed stage: the artwork in the xy plane (z = 0), one time code per frame"
    )

    root = UsdGeom.Xform.Define(stage, ROOT)
    stage.SetDefaultPrim(root.GetPrim())

    lo, hi = packing.container_outer.min(axis=0), packing.container_outer.max(axis=0)
    side = float(np.max(hi - lo)) if len(packing.container_outer) else 0.0
    time_scale = side if side > 0.0 and math.isfinite(side) else 1.0
    width = time_scale * CURVE_WIDTH_FRACTION

    provenance = {
        "toolVersion": _tool_version(),
        "scenePath": str(packing.scene_path),
        "seed": packing.seed,
        "iterations": packing.iterations,
        "stopReason": packing.stop_reason,
        "wallTimeSeconds": packing.wall_time_s,
        "device": packing.device,
        "options": dict(packing.options),
        "sizes": dict(packing.sizes),
        "metrics": dict(metrics or {}),
        "frames": count,
        "framesPerSecond": fps,
        "loop": bool(packing.loop),
        "frameTimes": [float(f.time) for f in frames],
        "sourceStartTimeCode": packing.start_time_code,
        "sourceEndTimeCode": packing.end_time_code,
        "elementCount": len(packing.elements),
        "upAxis": str(UP_AXIS),
        "curveWidth": width,
        "spacetimeTimeScale": time_scale,
        "spacetimeAxes": "x, y, t * spacetimeTimeScale (t in [0, 1])",
        "guides": {name: {"targets": json.dumps(g["targets"])} for name, g in packing.guides.items()},
        "loopTo": dict(packing.loop_partners),
        "sliceTimes": [float(t) for t in np.mean([e.slice_times for e in packing.elements], axis=0)]
        if packing.elements else [],
        "scriptedArea": _scripted_area_provenance(packing, frames),
    }
    root.GetPrim().SetCustomData(_usd_dict(provenance))

    _define_curves(
        stage, CONTAINER, [packing.container_outer, *packing.container_holes], width, _CONTAINER_COLOR, times=None
    )

    UsdGeom.Xform.Define(stage, ELEMENTS)
    spacetime = UsdGeom.Xform.Define(stage, SPACETIME)
    spacetime.GetPrim().SetCustomData(
        {"timeScale": time_scale, "axes": "x, y, t * timeScale; t in [0, 1] is animation time"}
    )

    prim_names = unique_identifiers([e.name for e in packing.elements], fallback="element")
    for k, (element, prim_name) in enumerate(zip(packing.elements, prim_names)):
        per_frame = [f.elements[k] for f in frames]
        _author_element(stage, f"{ELEMENTS}/{prim_name}", element, per_frame, width)
        _author_spacetime(stage, f"{SPACETIME}/{prim_name}", element, per_frame[0], time_scale)
    return stage


def _scripted_area_provenance(packing: Packing, frames: list[Frame]) -> dict | None:
    """{element name: JSON text of its scripted area at each frame} (`solver.frames.scripted_areas`),
    what the size-steadiness metric judges the packed areas against; only elements that kept
    their rest slices; None when none did. Keyed as the metrics name elements (a repeated name
    gets "#2", ...), so two elements of one name keep one entry each."""
    from solver.frames import scripted_areas
    from exporters.metrics import _unique_names  # lazily: shapely is only needed here

    times = [float(f.time) for f in frames]
    out = {}
    for name, element in zip(_unique_names([e.name for e in packing.elements]), packing.elements):
        areas = scripted_areas(element, times)
        if areas is not None:
            out[name] = json.dumps(areas)  # JSON text, like the guides' targets: one plain string per element
    return out or None


def _author_element(stage: Usd.Stage, prim_path: str, element, per_frame: list[ElementFrame], width: float) -> None:
    xform = UsdGeom.Xform.Define(stage, prim_path)
    xform.GetPrim().SetCustomData(
        {"elementName": str(element.name), "sourcePrim": str(element.source_prim), "guided": bool(element.guided)}
    )
    times = range(len(per_frame))

    _define_curves(
        stage, f"{prim_path}/Outline", [ef.silhouette for ef in per_frame], width, _OUTLINE_COLOR, times=times
    )

    first = per_frame[0]
    faces = np.asarray(first.fill_faces, dtype=np.int64).reshape(-1, 3)
    mesh = UsdGeom.Mesh.Define(stage, f"{prim_path}/Fill")
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(faces)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1).astype(np.int32)))
    if _signed_area(np.asarray(first.fill_points, dtype=np.float64), faces) < 0.0:
        # Clockwise triangles: say so, so that computed normals face +z, towards a top view.
        mesh.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    colors = np.asarray(first.fill_colors, dtype=np.float64).reshape(-1, 3)
    color_var = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.uniform)
    color_var.Set(Vt.Vec3fArray.FromNumpy(colors.astype(np.float32)))
    points_attr, extent_attr = mesh.CreatePointsAttr(), mesh.CreateExtentAttr()
    for t, ef in zip(times, per_frame):
        pts = _xyz(ef.fill_points)
        points_attr.Set(Vt.Vec3fArray.FromNumpy(pts), Usd.TimeCode(t))
        extent_attr.Set(_extent(pts, 0.0), Usd.TimeCode(t))

    paths_prim = UsdGeom.Xform.Define(stage, f"{prim_path}/Paths")
    # The paths repeat what Fill shows; they are data for redrawing the artwork, hidden by default.
    paths_prim.CreatePurposeAttr(UsdGeom.Tokens.guide)
    source_names = [p.name for p in element.paths]
    count = len(first.paths)
    wanted = [source_names[j] if j < len(source_names) else f"path{j}" for j in range(count)]
    for j, name in enumerate(unique_identifiers(wanted, fallback="path")):
        curves = _define_curves(
            stage,
            f"{prim_path}/Paths/{name}",
            [ef.paths[j].loops for ef in per_frame],
            width,
            tuple(np.asarray(first.paths[j].color, dtype=np.float64).reshape(3)),
            times=times,
        )
        curves.GetPrim().SetCustomData({"pathName": wanted[j], "paintOrder": j})


def _author_spacetime(stage: Usd.Stage, prim_path: str, element, first: ElementFrame, time_scale: float) -> None:
    slices = np.asarray(element.slice_vertices, dtype=np.float64)
    n_s, nv = slices.shape[0], slices.shape[1]
    z = np.repeat(np.asarray(element.slice_times, dtype=np.float64) * time_scale, nv)
    pts = np.column_stack([slices.reshape(-1, 2), z]).astype(np.float32) if n_s * nv else np.zeros((0, 3), np.float32)
    faces = np.asarray(element.envelope_faces, dtype=np.int64).reshape(-1, 3)
    mesh = UsdGeom.Mesh.Define(stage, prim_path)
    mesh.CreatePurposeAttr(UsdGeom.Tokens.guide)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(faces)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1).astype(np.int32)))
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateExtentAttr(_extent(pts, 0.0))
    colors = np.asarray(first.fill_colors, dtype=np.float64).reshape(-1, 3)
    color = colors.mean(axis=0) if len(colors) else np.asarray(_FALLBACK_COLOR)
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([tuple(map(float, color))]))
    mesh.GetPrim().SetCustomData({
        "elementName": str(element.name),
        "timeScale": time_scale,
        "verticesPerSlice": int(nv),
        "boundaryCount": int(len(element.boundary)),
        "guided": bool(element.guided),
        **_slice_triangles_data(element),
    })


def _slice_triangles_data(element) -> dict:
    """The slice triangulation as customData, flat int[]: the envelope's faces alone do not give
    it back, and `apak render --meshes` draws it. Nothing for an element without one."""
    tris = np.asarray(element.triangles, dtype=np.int64).reshape(-1, 3)
    if not len(tris):
        return {}
    return {"sliceTriangles": Vt.IntArray.FromNumpy(tris.reshape(-1).astype(np.int32))}


def _define_curves(stage: Usd.Stage, prim_path: str, loops, width: float, color, times) -> UsdGeom.BasisCurves:
    """Closed linear curves, one per loop. Static when `times` is None (`loops` is one list of
    loops), else `loops` holds one list of loops per time code in `times`."""
    per_time = [loops] if times is None else list(loops)
    counts = [len(lp) for lp in per_time[0]]
    curves = UsdGeom.BasisCurves.Define(stage, prim_path)
    curves.CreateTypeAttr(UsdGeom.Tokens.linear)
    curves.CreateWrapAttr(UsdGeom.Tokens.periodic)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray(counts))
    curves.CreateWidthsAttr(Vt.FloatArray([width]))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([tuple(float(c) for c in color)]))
    points_attr, extent_attr = curves.CreatePointsAttr(), curves.CreateExtentAttr()
    for k, frame_loops in enumerate(per_time):
        pts = _xyz(np.concatenate([np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in frame_loops]) if counts else np.zeros((0, 2)))
        code = Usd.TimeCode.Default() if times is None else Usd.TimeCode(times[k])
        points_attr.Set(Vt.Vec3fArray.FromNumpy(pts), code)
        extent_attr.Set(_extent(pts, width), code)
    return curves


def _export_atomically(layer: Sdf.Layer, target: str) -> None:
    try:
        with atomic_path(target) as tmp:
            try:
                ok = layer.Export(str(tmp))
            except Tf.ErrorException as exc:
                raise SceneError(f"could not write the stage: {_tf_message(exc)}", file=target) from None
            if not ok:
                raise SceneError("could not write the stage", file=target)
    except OSError as exc:
        raise SceneError(f"could not write: {exc.strerror or exc}", file=target) from None


# --------------------------------------------------------------------------------------------
# reading


def read_spacetime(path) -> tuple[ContainerShape, list[PackedElement]]:
    """The envelopes of a packed stage as PackedElements that carry slices, envelope faces and the
    slice triangulation (empty from a stage written before it was kept), but no artwork: what the
    spacetime view and `apak render --meshes` need."""
    file = os.path.abspath(os.fspath(path))
    stage = _open_stage(file)
    container = _read_container(stage, file)
    root = stage.GetPrimAtPath(SPACETIME)
    if not root:
        raise SceneError("not a packed stage: there is no Spacetime prim", file=file, prim=SPACETIME)
    elements = []
    empty = BoundPoints(triangle=np.zeros(0, np.int64), bary=np.zeros((0, 3)))
    for prim in root.GetChildren():
        data = prim.GetCustomData()
        nv, nb = int(data.get("verticesPerSlice", 0)), int(data.get("boundaryCount", 0))
        scale = float(data.get("timeScale", 1.0)) or 1.0
        points = np.asarray(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(UsdGeom.Mesh(prim).GetFaceVertexIndicesAttr().Get(), dtype=np.int64).reshape(-1, 3)
        if nv < 3 or nb < 3 or len(points) % nv:
            raise SceneError("the envelope does not say its vertices per slice and boundary count", file=file,
                             prim=str(prim.GetPath()), attribute="customData:verticesPerSlice")
        slices = points.reshape(-1, nv, 3)
        elements.append(PackedElement(
            name=str(data.get("elementName", prim.GetName())), source_prim="", guided=bool(data.get("guided", False)),
            slice_times=slices[:, 0, 2] / scale, slice_vertices=slices[:, :, :2],
            triangles=_read_slice_triangles(prim, data, nv, file), boundary=np.arange(nb, dtype=np.int64),
            paths=[], silhouette=[],
            fill=BoundFill(points=empty, faces=np.zeros((0, 3), np.int64), face_colors=np.zeros((0, 3))),
            envelope_faces=faces,
        ))
    return container, elements


def _read_slice_triangles(prim: Usd.Prim, data: dict, nv: int, file: str) -> np.ndarray:
    """customData sliceTriangles as (m, 3) int64; empty where the stage does not have it."""
    value = data.get("sliceTriangles")
    if value is None:
        return np.zeros((0, 3), np.int64)
    flat = np.asarray(list(value), dtype=np.int64)
    if len(flat) % 3 or (len(flat) and (flat.min() < 0 or flat.max() >= nv)):
        raise SceneError(f"{len(flat)} indices: not whole triangles into the {nv} vertices of a slice",
                         file=file, prim=str(prim.GetPath()), attribute="customData:sliceTriangles")
    return flat.reshape(-1, 3)


def read_packed_stage(path) -> tuple[ContainerShape, list[Frame], dict]:
    """Frames from a packed stage alone: the Paths (with colours), the Outline as silhouette, the Fill.

    Returns (container, frames, info) with info = {frames, fps, loop, provenance, ...}, provenance
    being /Packing's customData as plain Python values. A file that is not a packed stage raises
    SceneError naming the file, prim and attribute.
    """
    file = os.path.abspath(os.fspath(path))
    stage = _open_stage(file)
    root = stage.GetPrimAtPath(ROOT)
    if not root:
        raise SceneError("not a packed stage: there is no /Packing prim", file=file, prim=ROOT)
    provenance = _plain(_authored_custom_data(root))

    if not stage.HasAuthoredTimeCodeRange():
        raise SceneError("the stage sets no startTimeCode and endTimeCode", file=file)
    start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    count = int(round(end - start)) + 1
    if count < 1 or not math.isclose(end - start + 1, count):
        raise SceneError(f"time codes {start} .. {end} do not make whole frames", file=file)
    declared = provenance.get("frames")
    if declared is not None and declared != count:
        raise SceneError(
            f"customData says {declared} frames, the time codes {start:g} .. {end:g} make {count}",
            file=file, prim=ROOT, attribute="customData:frames",
        )
    codes = [start + i for i in range(count)]
    layer = stage.GetRootLayer()
    if layer.HasFramesPerSecond():
        fps = float(stage.GetFramesPerSecond())
    else:
        fps = float(provenance.get("framesPerSecond", stage.GetFramesPerSecond()))
    loop = bool(provenance.get("loop", False))
    times = provenance.get("frameTimes")
    if not isinstance(times, list) or len(times) != count:
        times = [float(t) for t in frame_times(count, loop)]

    container = _read_container(stage, file)

    elements_prim = stage.GetPrimAtPath(ELEMENTS)
    if not elements_prim:
        raise SceneError("not a packed stage: there is no Elements prim", file=file, prim=ELEMENTS)
    per_element = [_read_element(child, file, codes) for child in elements_prim.GetChildren()]

    frames = [
        Frame(index=i, time=float(times[i]), elements=[element[i] for element in per_element]) for i in range(count)
    ]
    info = {
        "frames": count,
        "fps": fps,
        "loop": loop,
        "provenance": provenance,
        "start_time_code": start,
        "end_time_code": end,
        "up_axis": str(UsdGeom.GetStageUpAxis(stage)),
        "meters_per_unit": float(UsdGeom.GetStageMetersPerUnit(stage)),
        "time_scale": float(provenance.get("spacetimeTimeScale", 1.0)),
    }
    return container, frames, info


def _read_container(stage: Usd.Stage, file: str) -> ContainerShape:
    prim = stage.GetPrimAtPath(CONTAINER)
    if not prim:
        raise SceneError("not a packed stage: there is no Container prim", file=file, prim=CONTAINER)
    if not prim.IsA(UsdGeom.BasisCurves):
        raise SceneError(f"the container must be a BasisCurves prim, not {prim.GetTypeName() or 'typeless'}", file=file, prim=CONTAINER)
    curves = UsdGeom.BasisCurves(prim)
    counts = _static_counts(curves.GetCurveVertexCountsAttr(), file)
    attr = curves.GetPointsAttr()
    samples = attr.GetTimeSamples()
    value = attr.Get(Usd.TimeCode(samples[0]) if samples else Usd.TimeCode.Default())
    if value is None:
        raise SceneError("has no value", file=file, prim=CONTAINER, attribute="points")
    loops = _split(_xy(value), counts, file, CONTAINER, "points")
    if not loops:
        raise SceneError("the container has no outline", file=file, prim=CONTAINER, attribute="curveVertexCounts")
    return ContainerShape(outer=loops[0], holes=loops[1:])


def _read_element(prim: Usd.Prim, file: str, codes: list[float]) -> list[ElementFrame]:
    base = str(prim.GetPath())
    name = _authored_custom_data(prim).get("elementName", prim.GetName())
    outline_prim = prim.GetChild("Outline")
    if not outline_prim or not outline_prim.IsA(UsdGeom.BasisCurves):
        raise SceneError("the element has no Outline BasisCurves", file=file, prim=f"{base}/Outline")
    silhouettes = _read_curves(outline_prim, file, codes)

    fill_prim = prim.GetChild("Fill")
    if not fill_prim or not fill_prim.IsA(UsdGeom.Mesh):
        raise SceneError("the element has no Fill Mesh", file=file, prim=f"{base}/Fill")
    fill_points, faces, colors = _read_fill(fill_prim, file, codes)

    paths: list[tuple[np.ndarray, list[list[np.ndarray]]]] = []
    paths_prim = prim.GetChild("Paths")
    if paths_prim:
        for child in paths_prim.GetChildren():
            if not child.IsA(UsdGeom.BasisCurves):
                continue
            color = _read_color(UsdGeom.BasisCurves(child), 1, file)[0]
            paths.append((color, _read_curves(child, file, codes)))

    return [
        ElementFrame(
            name=str(name),
            paths=[PathFrame(color=color, loops=loops[i]) for color, loops in paths],
            silhouette=silhouettes[i],
            fill_points=fill_points[i],
            fill_faces=faces,
            fill_colors=colors,
        )
        for i in range(len(codes))
    ]


def _read_curves(prim: Usd.Prim, file: str, codes: list[float]) -> list[list[np.ndarray]]:
    curves = UsdGeom.BasisCurves(prim)
    counts = _static_counts(curves.GetCurveVertexCountsAttr(), file)
    values = _sampled(curves.GetPointsAttr(), file, codes, sum(counts))
    return [_split(v, counts, file, str(prim.GetPath()), "points") for v in values]


def _read_fill(prim: Usd.Prim, file: str, codes: list[float]):
    mesh = UsdGeom.Mesh(prim)
    where = str(prim.GetPath())
    counts = _static_counts(mesh.GetFaceVertexCountsAttr(), file)
    if any(c != 3 for c in counts):
        raise SceneError("the fill must be triangles: every face count 3", file=file, prim=where, attribute="faceVertexCounts")
    indices = _static_counts(mesh.GetFaceVertexIndicesAttr(), file)
    if len(indices) != 3 * len(counts):
        raise SceneError(
            f"{len(indices)} indices for {len(counts)} triangles", file=file, prim=where, attribute="faceVertexIndices"
        )
    faces = np.asarray(indices, dtype=np.int64).reshape(-1, 3)
    points = _sampled(mesh.GetPointsAttr(), file, codes, None)
    n_points = len(points[0]) if points else 0
    if faces.size and (faces.min() < 0 or faces.max() >= n_points):
        raise SceneError(f"indices outside the {n_points} points", file=file, prim=where, attribute="faceVertexIndices")
    colors = _read_color(mesh, len(faces), file)
    return points, faces, colors


def _read_color(gprim: UsdGeom.Gprim, count: int, file: str) -> np.ndarray:
    """displayColor as (count, 3): `count` values, or one constant value repeated."""
    primvar = gprim.GetDisplayColorPrimvar()
    if not primvar or not primvar.HasValue():
        return np.tile(np.asarray(_FALLBACK_COLOR, dtype=np.float64), (count, 1))
    value = primvar.ComputeFlattened(Usd.TimeCode.EarliestTime())
    colors = np.asarray(value, dtype=np.float64).reshape(-1, 3)
    if len(colors) == count:
        return colors
    if len(colors) == 1:
        return np.tile(colors, (count, 1))
    raise SceneError(
        f"{len(colors)} colours for {count} {'faces' if count != 1 else 'curve set'}",
        file=file, prim=str(gprim.GetPath()), attribute="primvars:displayColor",
    )


def _static_counts(attr: Usd.Attribute, file: str) -> list[int]:
    where, name = str(attr.GetPrimPath()), attr.GetName()
    if attr.GetNumTimeSamples() > 1:
        raise SceneError("topology must be static, it is time-sampled", file=file, prim=where, attribute=name)
    value = attr.Get(Usd.TimeCode.EarliestTime())
    if value is None:
        raise SceneError("has no value", file=file, prim=where, attribute=name)
    return [int(v) for v in value]


def _sampled(attr: Usd.Attribute, file: str, codes: list[float], length: int | None) -> list[np.ndarray]:
    """The attribute's (N, 2) xy value at every frame. Time samples, when there are any, must sit
    exactly on the frames' time codes; a value with no time samples holds for every frame."""
    where, name = str(attr.GetPrimPath()), attr.GetName()
    samples = attr.GetTimeSamples()
    if samples:
        if len(samples) != len(codes) or not np.allclose(samples, codes):
            raise SceneError(
                f"has {len(samples)} time samples, the stage has {len(codes)} frames "
                f"(time codes {codes[0]:g} .. {codes[-1]:g})",
                file=file, prim=where, attribute=name,
            )
        values = [attr.Get(Usd.TimeCode(c)) for c in codes]
    else:
        static = attr.Get(Usd.TimeCode.Default())
        if static is None:
            raise SceneError("has no value", file=file, prim=where, attribute=name)
        values = [static] * len(codes)
    out = [_xy(v) for v in values]
    sizes = {len(v) for v in out}
    expected = length if length is not None else len(out[0])
    if sizes != {expected}:
        raise SceneError(
            f"point counts {sorted(sizes)} across frames, expected {expected} at every frame",
            file=file, prim=where, attribute=name,
        )
    return out


def _split(points: np.ndarray, counts: list[int], file: str, prim: str, attribute: str) -> list[np.ndarray]:
    if sum(counts) != len(points):
        raise SceneError(
            f"{len(points)} points for curve vertex counts totalling {sum(counts)}", file=file, prim=prim, attribute=attribute
        )
    ends = np.cumsum(counts)[:-1] if counts else []
    return [part.copy() for part in np.split(points, ends)] if counts else []


def _open_stage(file: str) -> Usd.Stage:
    if not os.path.isfile(file):
        raise SceneError("no such file", file=file)
    try:
        # An anonymous copy: always the file's current contents, whatever else this process holds open.
        layer = Sdf.Layer.OpenAsAnonymous(file)
    except Tf.ErrorException as exc:
        raise SceneError(f"not a USD file: {_tf_message(exc)}", file=file) from None
    if layer is None:
        raise SceneError("not a USD file", file=file)
    try:
        return Usd.Stage.Open(layer)
    except Tf.ErrorException as exc:
        raise SceneError(f"cannot open the stage: {_tf_message(exc)}", file=file) from None


# --------------------------------------------------------------------------------------------
# validation


def validate_stage_report(path) -> dict[str, list[str]]:
    """Run every registered OpenUSD validator (pxr.UsdValidation) on the stage at `path`, at every
    time code. Returns {"errors": [...], "warnings": [...], "infos": [...]}, each message one line:
    `site: message (validator.error)`."""
    from pxr import UsdValidation

    file = os.path.abspath(os.fspath(path))
    stage = _open_stage(file)
    anon = stage.GetRootLayer().identifier
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(list(registry.GetOrLoadAllValidators()))
    found = context.Validate(stage)
    report: dict[str, list[str]] = {"errors": [], "warnings": [], "infos": []}
    kinds = {
        UsdValidation.ValidationErrorType.Error: "errors",
        UsdValidation.ValidationErrorType.Warn: "warnings",
        UsdValidation.ValidationErrorType.Info: "infos",
    }
    for err in found:
        if err.HasNoError():
            continue
        key = kinds.get(err.GetType())
        if key is None:
            continue
        sites = ", ".join(_site_name(s) for s in err.GetSites()) or file
        message = f"{sites}: {err.GetMessage()} ({err.GetIdentifier()})"
        report[key].append(message.replace(anon, file))
    return report


def validate_stage(path) -> list[str]:
    """The errors OpenUSD's validators find in the stage at `path`; empty when it is clean."""
    return validate_stage_report(path)["errors"]


def _site_name(site) -> str:
    if site.IsProperty():
        return str(site.GetProperty().GetPath())
    if site.IsPrim():
        return str(site.GetPrim().GetPath())
    layer = site.GetLayer()
    return layer.identifier if layer else "?"


# --------------------------------------------------------------------------------------------
# names and values


def unique_identifiers(names: Sequence[str], fallback: str = "item") -> list[str]:
    """Valid, unique USD prim names for `names`, in order: invalid characters become '_', a
    leading digit gets a '_' prefix, and repeats get '_2', '_3', … suffixes."""
    used: set[str] = set()
    out = []
    for raw in names:
        # ASCII only: USD accepts Unicode names, but not every DCC importer does.
        name = re.sub(r"[^A-Za-z0-9_]", "_", str(raw))
        if not name.strip("_"):
            name = fallback
        elif name[0].isdigit():
            name = "_" + name
        candidate, n = name, 2
        while candidate in used:
            candidate, n = f"{name}_{n}", n + 1
        used.add(candidate)
        out.append(candidate)
    return out


def _usd_dict(data: Mapping) -> dict:
    """A dict USD can hold as customData: str keys; str, int, float, bool, typed arrays and
    nested dicts as values. Numpy scalars become Python ones; None is left out; anything else
    is written as its JSON (or str) text."""
    out = {}
    for key, value in data.items():
        converted = _usd_value(value)
        if converted is not None and str(key):
            out[str(key)] = converted
    return out


def _usd_value(value):
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value) if -(2**63) <= int(value) < 2**63 else str(int(value))
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, Mapping):
        return _usd_dict(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        array = np.asarray(value, dtype=object) if not isinstance(value, np.ndarray) else value
        if array.ndim == 1:
            items = list(array)
            if all(isinstance(v, (bool, np.bool_)) for v in items) and items:
                return Vt.BoolArray([bool(v) for v in items])
            if all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in items) and items:
                ints = [int(v) for v in items]
                if all(-(2**31) <= v < 2**31 for v in ints):
                    return Vt.IntArray(ints)
                if all(-(2**63) <= v < 2**63 for v in ints):
                    return Vt.Int64Array(ints)
            if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) for v in items):
                return Vt.DoubleArray([float(v) for v in items])
            if all(isinstance(v, str) for v in items):
                return Vt.StringArray(items)
        return _as_text(value)
    return _as_text(value)


def _as_text(value) -> str:
    try:
        return json.dumps(value.tolist() if isinstance(value, np.ndarray) else value, default=str)
    except (TypeError, ValueError):
        return str(value)


def _plain(value):
    """customData back as plain Python: dicts, lists, str, int, float, bool."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (str, bool, int, float)):
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    try:
        return [_plain(v) for v in list(value)]
    except TypeError:
        return str(value)


def _authored_custom_data(prim: Usd.Prim) -> dict:
    """The customData the layers author on the prim, without the schema's own (userDocBrief)."""
    merged: dict = {}
    for spec in reversed(prim.GetPrimStack()):
        _merge(merged, dict(spec.customData))
    return merged


def _merge(into: dict, data: Mapping) -> None:
    for key, value in data.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value


def _tool_version() -> str:
    try:
        from importlib.metadata import version

        return version("animationpak")
    except Exception:  # not installed: running from a checkout
        return "0.1.0+checkout"


def _tf_message(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    last = lines[-1] if lines else str(exc)
    match = re.search(r": '(.*)'$", last)
    return match.group(1) if match else last


# --------------------------------------------------------------------------------------------
# geometry helpers


def _xyz(points) -> np.ndarray:
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([xy, np.zeros(len(xy))]).astype(np.float32)


def _xy(value) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64).reshape(-1, 3)
    return array[:, :2].copy()


def _extent(points: np.ndarray, width: float) -> Vt.Vec3fArray:
    if len(points) == 0:
        return Vt.Vec3fArray([(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)])
    pad = 0.5 * width
    lo = points.min(axis=0).astype(np.float64) - pad
    hi = points.max(axis=0).astype(np.float64) + pad
    return Vt.Vec3fArray([tuple(map(float, lo)), tuple(map(float, hi))])


def _signed_area(points: np.ndarray, faces: np.ndarray) -> float:
    if not len(faces) or not len(points):
        return 0.0
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    return float(0.5 * np.sum((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])))
