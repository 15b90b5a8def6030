"""Writing a Packing as a packed stage, its motion as key-reduced time samples, atomically."""

from __future__ import annotations

import json
import math
import os

import numpy as np

from apak_scene.atomic import atomic_path  # isort: skip
from apak_scene.errors import SceneError  # isort: skip
from pxr import Sdf, Tf, Usd, UsdGeom, UsdUtils, Vt  # isort: skip

from exporters.container import packing_container
from exporters.key_reduction import (
    element_frame_from_points,
    element_track,
    float32_margin,
    knot_keys,
    resolve_tolerance,
)
from exporters.usd_stage.dcc import Materials, author_camera, author_container_mesh, author_kinds
from exporters.usd_stage.layout import (
    CAMERA,
    CONTAINER,
    CONTAINER_COLOR,
    CURVE_WIDTH_FRACTION,
    ELEMENTS,
    OUTLINE_COLOR,
    OUTLINE_START,
    ROOT,
    SPACETIME,
    UP_AXIS,
    USD_EXTENSIONS,
    codes_per_loop,
)
from exporters.usd_stage.values import (
    extent,
    mean_fill_color,
    set_point_samples,
    signed_mesh_area,
    tf_message,
    tool_version,
    unique_identifiers,
    usd_dict,
)
from solver.result.frames import ElementFrame, Frame, element_keys, frame_times, frames_from_packing
from solver.result.packing import Packing


def write_packed_stage(
    packing: Packing,
    path,
    frames: list[Frame] | None = None,
    frames_per_second=None,
    metrics: dict | None = None,
    *,
    meters_per_unit: float | None = None,
    tolerance: float | None = None,
) -> str:
    """Write `packing` as a packed stage at `path` (.usda, .usdc, .usd, or .usdz: a package holding it as
    .usdc); return the absolute path.

    `frames` defaults to `frames_from_packing(packing)`; `frames_per_second` to the packing's;
    `meters_per_unit` to the packing's (its scene's metersPerUnit). Each element's points are
    sampled at the keys `exporters.key_reduction.knot_keys` keeps: at its slice times (fractional
    time codes, frame k at code k), where its motion turns, and at the first and last frame.
    Linear interpolation between the samples, as USD does, gives every frame within `tolerance`
    (scene units; default `default_tolerance`, 0.01 % of the container's diagonal; 0 samples
    every frame instead), recorded in the provenance as keyTolerance. The file appears
    whole or not at all: the stage goes to a temporary file beside the target, which is then
    renamed over it, so a failure leaves any earlier file as it was.
    """
    target = os.path.abspath(os.fspath(path))
    folder, base = os.path.split(target)
    ext = os.path.splitext(base)[1].lower()
    if ext not in USD_EXTENSIONS:
        raise SceneError(
            f"cannot write a stage with extension {ext or '(none)'!r}: use .usda, .usdc, .usd or .usdz", file=target
        )
    if not os.path.isdir(folder):
        raise SceneError(f"output folder {folder} does not exist", file=target)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SceneError(f"output folder {folder} is not writable", file=target)
    if os.path.isdir(target):
        raise SceneError("the output path is a folder", file=target)

    fps = _positive_number(
        packing.frames_per_second if frames_per_second is None else frames_per_second, "frames per second", target
    )
    mpu = _positive_number(
        packing.meters_per_unit if meters_per_unit is None else meters_per_unit, "metersPerUnit", target
    )
    try:
        key_tolerance = resolve_tolerance(tolerance, packing_container(packing))
    except ValueError as err:
        raise SceneError(str(err), file=target) from None

    if frames is None:
        frames = frames_from_packing(packing)
    frames = list(frames)
    try:
        _check_frames(packing, frames)
    except SceneError as err:
        raise err.with_file(target) from None

    stage = _build_stage(packing, frames, fps, mpu, metrics, key_tolerance)
    _export_atomically(stage.GetRootLayer(), target)
    return target


def _positive_number(value, what: str, target: str) -> float:
    """`value` as a finite positive float, else a SceneError naming the output file."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise SceneError(f"{what} must be a number, not {value!r}", file=target) from None
    if not (math.isfinite(number) and number > 0.0):
        raise SceneError(f"{what} must be positive, not {number}", file=target)
    return number


def _check_frames(packing: Packing, frames: list[Frame]) -> None:
    """The frames must be cuts of this packing with one topology throughout, as the stage fixes it."""
    if not frames:
        raise SceneError("there are no frames to write")
    names = [e.name for e in packing.elements]
    if packing.container_keys is not None:
        # The container's samples sit at the time codes of these times: other frames would leave it out of step.
        expected = frame_times(len(frames), packing.loop)
        if not np.allclose([f.time for f in frames], expected, rtol=0.0, atol=1e-9):
            raise SceneError(
                f"an animated container needs the {len(frames)} frames at the evenly spaced frame "
                "times (solver.result.frames.frame_times), not at other times"
            )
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


def _build_stage(
    packing: Packing, frames: list[Frame], fps: float, mpu: float, metrics: dict | None, key_tolerance: float
) -> Usd.Stage:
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

    # The camera frames the container at every time, so that it holds still while the container moves.
    lo, hi = packing_container(packing).bounds
    side = float(np.max(hi - lo)) if len(packing.container_outer) else 0.0
    time_scale = side if side > 0.0 and math.isfinite(side) else 1.0
    width = time_scale * CURVE_WIDTH_FRACTION

    provenance = {
        "toolVersion": tool_version(),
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
        "keyTolerance": key_tolerance,
        "loop": bool(packing.loop),
        "frameTimes": [float(f.time) for f in frames],
        "sourceStartTimeCode": packing.start_time_code,
        "sourceEndTimeCode": packing.end_time_code,
        "elementCount": len(packing.elements),
        "upAxis": str(UP_AXIS),
        "sourceUpAxis": str(packing.up_axis),
        "sourceTimeCodesPerSecond": float(packing.time_codes_per_second),
        "camera": CAMERA,
        "curveWidth": width,
        "spacetimeTimeScale": time_scale,
        "spacetimeAxes": "x, y, t * spacetimeTimeScale (t in [0, 1])",
        "guides": {name: {"targets": json.dumps(g["targets"])} for name, g in packing.guides.items()},
        "loopTo": dict(packing.loop_partners),
        "sliceTimes": [float(t) for t in np.mean([e.slice_times for e in packing.elements], axis=0)]
        if packing.elements
        else [],
        "scriptedArea": _scripted_area_provenance(packing, frames),
    }
    root.GetPrim().SetCustomData(usd_dict(provenance))

    container_samples = _container_samples(packing, count)
    if container_samples is None:
        _define_curves(
            stage, CONTAINER, [packing.container_outer, *packing.container_holes], width, CONTAINER_COLOR, times=None
        )
    else:
        codes, loops = zip(*container_samples)
        curves = _define_curves(stage, CONTAINER, loops, width, CONTAINER_COLOR, times=codes)
        curves.GetPrim().SetCustomData({"periodic": bool(packing.container_keys.periodic)})

    UsdGeom.Xform.Define(stage, ELEMENTS)
    spacetime = UsdGeom.Xform.Define(stage, SPACETIME)
    spacetime.GetPrim().SetCustomData(
        {"timeScale": time_scale, "axes": "x, y, t * timeScale; t in [0, 1] is animation time"}
    )

    materials = Materials(stage)
    author_container_mesh(
        stage, packing.container_outer, list(packing.container_holes), time_scale, materials, samples=container_samples
    )
    author_camera(stage, lo, hi, time_scale)

    times_of_frames = np.asarray([f.time for f in frames], dtype=np.float64)
    prim_names = unique_identifiers([e.name for e in packing.elements], fallback="element")
    element_paths = [f"{ELEMENTS}/{prim_name}" for prim_name in prim_names]
    for k, (element, prim_name) in enumerate(zip(packing.elements, prim_names)):
        per_frame = [f.elements[k] for f in frames]
        _author_element(stage, element_paths[k], element, per_frame, width, materials, key_tolerance, times_of_frames)
        _author_spacetime(stage, f"{SPACETIME}/{prim_name}", element, per_frame[0], time_scale)
    author_kinds(stage, element_paths)
    return stage


def _container_samples(packing: Packing, count: int) -> list[tuple[float, list[np.ndarray]]] | None:
    """An animated container's time samples as (time code, [outer, *holes]) (ContainerKeys.usd_samples:
    every key, and for a periodic animation its shape at t = 0 and the closing sample at t = 1, so
    that a DCC app interpolating between samples plays the last key into the first). None when the
    container is static."""
    keys = packing.container_keys
    if keys is None:
        return None
    per_loop = codes_per_loop(count, packing.loop)
    return [(t * per_loop, loops) for t, loops in keys.usd_samples(hold_ends=False)]


def _scripted_area_provenance(packing: Packing, frames: list[Frame]) -> dict | None:
    """{element name: JSON text of its scripted area at each frame} (`solver.result.frames.scripted_areas`),
    what the size-steadiness metric judges the packed areas against; only elements that kept
    their rest slices; None when none did. Keyed as the metrics name elements (a repeated name
    gets "#2", ...), so two elements of one name keep one entry each."""
    from solver.result.frames import scripted_areas

    times = [float(f.time) for f in frames]
    out = {}
    for name, element in zip(element_keys([e.name for e in packing.elements]), packing.elements):
        areas = scripted_areas(element, times)
        if areas is not None:
            out[name] = json.dumps(areas)  # JSON text, like the guides' targets: one plain string per element
    return out or None


def _author_element(
    stage: Usd.Stage,
    prim_path: str,
    element,
    per_frame: list[ElementFrame],
    width: float,
    materials: Materials,
    key_tolerance: float,
    times_of_frames: np.ndarray,
) -> None:
    xform = UsdGeom.Xform.Define(stage, prim_path)
    xform.GetPrim().SetCustomData(
        {"elementName": str(element.name), "sourcePrim": str(element.source_prim), "guided": bool(element.guided)}
    )
    # One key set for the element's Outline, Fill and Paths, so that its prims stay in step: keys
    # at its slice times, where its motion turns, fitted to the frames (which are linear between them).
    # The coordinates are written unrounded: rounding noise on short fill edges moves `apak
    # check`'s deformation figures by more than the reduction does.
    track = element_track(per_frame)
    budget = max(key_tolerance - float32_margin(track), 0.0) if key_tolerance else 0.0
    positions, key_points = knot_keys(track, budget, _slice_positions(element, times_of_frames))
    times = [float(code) for code in positions]
    first = per_frame[0]
    per_frame = [element_frame_from_points(first, points) for points in key_points]

    outline_path = f"{prim_path}/Outline"
    silhouettes = [ef.silhouette for ef in per_frame]
    _define_curves(stage, outline_path, silhouettes, width, OUTLINE_COLOR, times=times)

    faces = np.asarray(first.fill_faces, dtype=np.int64).reshape(-1, 3)
    mesh = UsdGeom.Mesh.Define(stage, f"{prim_path}/Fill")
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(faces)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1).astype(np.int32)))
    if signed_mesh_area(np.asarray(first.fill_points, dtype=np.float64), faces) < 0.0:
        # Clockwise triangles: say so, so that computed normals face +z, towards a top view.
        mesh.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    colors = np.asarray(first.fill_colors, dtype=np.float64).reshape(-1, 3)
    color_var = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.uniform)
    color_var.Set(Vt.Vec3fArray.FromNumpy(colors.astype(np.float32)))
    materials.bind_fill(mesh, colors, mean_fill_color(colors))
    set_point_samples(
        mesh.CreatePointsAttr(), mesh.CreateExtentAttr(), [[ef.fill_points] for ef in per_frame], times, 0.0
    )

    paths_prim = UsdGeom.Xform.Define(stage, f"{prim_path}/Paths")
    # The paths repeat what Fill shows; they are data for redrawing the artwork, hidden by default.
    paths_prim.CreatePurposeAttr(UsdGeom.Tokens.guide)
    source_names = [p.name for p in element.paths]
    count = len(first.paths)
    wanted = [source_names[j] if j < len(source_names) else f"path{j}" for j in range(count)]
    for j, name in enumerate(unique_identifiers(wanted, fallback="path")):
        loops = [ef.paths[j].loops for ef in per_frame]
        color = tuple(np.asarray(first.paths[j].color, dtype=np.float64).reshape(3))
        path_prim = f"{prim_path}/Paths/{name}"
        starts = _outline_starts(loops, silhouettes)
        if starts is not None:
            # The path is the silhouette (an element of one path, say), perhaps from another start
            # vertex: it takes its points from the Outline by a reference rather than storing every
            # key twice, and says where each of its loops starts.
            curves = _referencing_curves(stage, path_prim, outline_path, color)
            data = {"pathName": wanted[j], "paintOrder": j}
            if any(starts):
                data[OUTLINE_START] = Vt.IntArray(starts)
            curves.GetPrim().SetCustomData(data)
            continue
        curves = _define_curves(stage, path_prim, loops, width, color, times=times)
        curves.GetPrim().SetCustomData({"pathName": wanted[j], "paintOrder": j})


def _outline_starts(per_key_loops, per_key_silhouette) -> list[int] | None:
    """Where each loop of a path starts on the same loop of the silhouette, if the path is the
    silhouette at every key as the stage stores points (float32), each loop the silhouette's
    loop from some vertex on (the same at every key); else None."""
    if not per_key_loops or len(per_key_loops) != len(per_key_silhouette):
        return None

    def stored(loops):
        return [np.asarray(lp, dtype=np.float64).reshape(-1, 2).astype(np.float32) for lp in loops]

    keys = [(stored(a), stored(b)) for a, b in zip(per_key_loops, per_key_silhouette)]
    path0, outline0 = keys[0]
    if len(path0) != len(outline0) or any(p.shape != o.shape for p, o in zip(path0, outline0)):
        return None
    starts = []
    for i, (p, o) in enumerate(zip(path0, outline0)):
        if not len(p):
            starts.append(0)
            continue
        candidates = np.flatnonzero((o == p[0]).all(axis=1))
        start = next(
            (int(s) for s in candidates if all(np.array_equal(np.roll(b[i], -s, axis=0), a[i]) for a, b in keys)),
            None,
        )
        if start is None:
            return None
        starts.append(start)
    return starts


def _referencing_curves(stage: Usd.Stage, prim_path: str, source_path: str, color) -> UsdGeom.BasisCurves:
    """BasisCurves at `prim_path` that take everything from the curves at `source_path` by an internal
    reference (points, extent, counts, widths: composition gives any reader a complete BasisCurves)
    and author only their own displayColor."""
    curves = UsdGeom.BasisCurves.Define(stage, prim_path)
    curves.GetPrim().GetReferences().AddInternalReference(Sdf.Path(source_path))
    curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([tuple(float(c) for c in color)]))
    return curves


def _slice_positions(element, times_of_frames: np.ndarray) -> np.ndarray:
    """The element's slice times as frame positions (time codes): frame k at code k, linear
    between the frames' times; those outside the frames' times are left out."""
    slice_times = np.asarray(element.slice_times, dtype=np.float64).reshape(-1)
    if len(times_of_frames) < 2 or not len(slice_times):
        return np.zeros(0)
    inside = (slice_times > times_of_frames[0]) & (slice_times < times_of_frames[-1])
    return np.interp(slice_times[inside], times_of_frames, np.arange(len(times_of_frames), dtype=np.float64))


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
    mesh.CreateExtentAttr(extent(pts, 0.0))
    color = mean_fill_color(first.fill_colors)
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([tuple(map(float, color))]))
    mesh.GetPrim().SetCustomData(
        {
            "elementName": str(element.name),
            "timeScale": time_scale,
            "verticesPerSlice": int(nv),
            "boundaryCount": int(len(element.boundary)),
            "guided": bool(element.guided),
            **_slice_triangles_data(element),
        }
    )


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
    set_point_samples(curves.CreatePointsAttr(), curves.CreateExtentAttr(), per_time, times, width)
    return curves


def _export_atomically(layer: Sdf.Layer, target: str) -> None:
    try:
        with atomic_path(target) as tmp:
            try:
                if target.lower().endswith(".usdz"):
                    ok = _export_usdz(layer, str(tmp))
                else:
                    ok = layer.Export(str(tmp))
            except Tf.ErrorException as exc:
                raise SceneError(f"could not write the stage: {tf_message(exc)}", file=target) from None
            if not ok:
                raise SceneError("could not write the stage", file=target)
    except OSError as exc:
        raise SceneError(f"could not write: {exc.strerror or exc}", file=target) from None


def _export_usdz(layer: Sdf.Layer, package: str) -> bool:
    """The layer as .usdc, zipped into a usdz package at `package` by UsdUtils (which aligns the
    files as the format needs). The packed stage refers to no other file, so the package holds one."""
    import tempfile

    with tempfile.TemporaryDirectory(dir=os.path.dirname(package)) as folder:
        inner = os.path.join(folder, "packed.usdc")
        if not layer.Export(inner):
            return False
        # The packager names the package by its extension: write under .usdz, then the caller renames.
        zipped = os.path.join(folder, "packed.usdz")
        if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(inner), zipped):
            return False
        os.replace(zipped, package)
    return True


# --------------------------------------------------------------------------------------------
# reading
