"""Reading a packed stage back (frames, spacetime tubes, provenance) and validating it."""

from __future__ import annotations

import math
import os

import numpy as np

from apak_scene.errors import SceneError  # isort: skip
from apak_scene.load import open_stage as open_file_stage  # isort: skip
from pxr import Sdf, Tf, Usd, UsdGeom  # isort: skip

from apak_scene.scene import ContainerKeys
from exporters.container import AnimatedContainerShape, animated_container
from exporters.key_reduction import interpolate_keys
from exporters.usd_stage.layout import (
    CONTAINER,
    ELEMENTS,
    FALLBACK_COLOR,
    OUTLINE_START,
    ROOT,
    SPACETIME,
    codes_per_loop,
)
from exporters.usd_stage.values import authored_custom_data, plain, site_name, tf_message, xy
from solver.elements.bound_art import BoundFill, BoundPoints
from solver.result.frames import ContainerShape, ElementFrame, Frame, PathFrame, frame_times
from solver.result.packing import PackedElement

KEY_TIME_TOLERANCE = 1.0e-9  # a container sample this close to t = 1 is a periodic animation's closing one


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
        data = authored_custom_data(prim)
        nv, nb = int(data.get("verticesPerSlice", 0)), int(data.get("boundaryCount", 0))
        scale = float(data.get("timeScale", 1.0)) or 1.0
        points = np.asarray(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(UsdGeom.Mesh(prim).GetFaceVertexIndicesAttr().Get(), dtype=np.int64).reshape(-1, 3)
        if nv < 3 or nb < 3 or len(points) % nv:
            raise SceneError(
                "the envelope does not say its vertices per slice and boundary count",
                file=file,
                prim=str(prim.GetPath()),
                attribute="customData:verticesPerSlice",
            )
        slices = points.reshape(-1, nv, 3)
        elements.append(
            PackedElement(
                name=str(data.get("elementName", prim.GetName())),
                source_prim="",
                guided=bool(data.get("guided", False)),
                slice_times=slices[:, 0, 2] / scale,
                slice_vertices=slices[:, :, :2],
                triangles=_read_slice_triangles(prim, data, nv, file),
                boundary=np.arange(nb, dtype=np.int64),
                paths=[],
                silhouette=[],
                fill=BoundFill(points=empty, faces=np.zeros((0, 3), np.int64), face_colors=np.zeros((0, 3))),
                envelope_faces=faces,
            )
        )
    return container, elements


def _read_slice_triangles(prim: Usd.Prim, data: dict, nv: int, file: str) -> np.ndarray:
    """customData sliceTriangles as (m, 3) int64; empty where the stage does not have it."""
    value = data.get("sliceTriangles")
    if value is None:
        return np.zeros((0, 3), np.int64)
    flat = np.asarray(list(value), dtype=np.int64)
    if len(flat) % 3 or (len(flat) and (flat.min() < 0 or flat.max() >= nv)):
        raise SceneError(
            f"{len(flat)} indices: not whole triangles into the {nv} vertices of a slice",
            file=file,
            prim=str(prim.GetPath()),
            attribute="customData:sliceTriangles",
        )
    return flat.reshape(-1, 3)


def read_packed_stage(path) -> tuple[ContainerShape, list[Frame], dict]:
    """Frames from a packed stage alone: the Paths (with colours), the Outline as silhouette, the Fill.

    Returns (container, frames, info) with info = {frames, fps, loop, provenance, key_times, ...},
    provenance being /Packing's customData as plain Python values, key_times each element's
    time samples as animation times (its slice times the writer kept); the container is an
    `exporters.container.AnimatedContainerShape` where its points are time-sampled. A file that is not a packed stage
    raises
    SceneError naming the file, prim and attribute.
    """
    file = os.path.abspath(os.fspath(path))
    stage = _open_stage(file)
    root = stage.GetPrimAtPath(ROOT)
    if not root:
        raise SceneError("not a packed stage: there is no /Packing prim", file=file, prim=ROOT)
    provenance = plain(authored_custom_data(root))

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
            file=file,
            prim=ROOT,
            attribute="customData:frames",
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
    children = elements_prim.GetChildren()
    per_element = [_read_element(child, file, codes) for child in children]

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
        "key_times": [_key_times(child, codes, times) for child in children],
    }
    return container, frames, info


def _key_times(prim: Usd.Prim, codes: list[float], times) -> list[float]:
    """The animation times of an element's time samples (its Outline's, which its Fill and Paths
    share): where its motion may turn between frames, which the Lottie and animated SVG key at.
    Empty for an element without samples."""
    outline = prim.GetChild("Outline")
    samples = outline.GetAttribute("points").GetTimeSamples() if outline else []
    if not samples or len(codes) < 2:
        return []
    return [float(t) for t in np.interp(np.asarray(samples, dtype=np.float64), codes, np.asarray(times, float))]


def _read_container(stage: Usd.Stage, file: str) -> ContainerShape:
    prim = stage.GetPrimAtPath(CONTAINER)
    if not prim:
        raise SceneError("not a packed stage: there is no Container prim", file=file, prim=CONTAINER)
    if not prim.IsA(UsdGeom.BasisCurves):
        raise SceneError(
            f"the container must be a BasisCurves prim, not {prim.GetTypeName() or 'typeless'}",
            file=file,
            prim=CONTAINER,
        )
    curves = UsdGeom.BasisCurves(prim)
    counts = _static_counts(curves.GetCurveVertexCountsAttr(), file)
    attr = curves.GetPointsAttr()
    samples = attr.GetTimeSamples()
    if len(samples) > 1:
        return _read_animated_container(stage, prim, attr, samples, counts, file)
    value = attr.Get(Usd.TimeCode(samples[0]) if samples else Usd.TimeCode.Default())
    if value is None:
        raise SceneError("has no value", file=file, prim=CONTAINER, attribute="points")
    loops = _split(xy(value), counts, file, CONTAINER, "points")
    if not loops:
        raise SceneError("the container has no outline", file=file, prim=CONTAINER, attribute="curveVertexCounts")
    return ContainerShape(outer=loops[0], holes=loops[1:])


def _read_animated_container(
    stage: Usd.Stage, prim: Usd.Prim, attr: Usd.Attribute, samples: list[float], counts: list[int], file: str
) -> AnimatedContainerShape:
    """A container whose points are time-sampled, as `write_packed_stage` writes an animated one:
    a sample at every key, time code = start + t * `codes_per_loop`; a periodic animation
    (customData periodic, by default the stage's loop) ends with its closing sample at t = 1,
    which is its first key again and is left out of the keys."""
    start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    loop = bool(plain(authored_custom_data(stage.GetPrimAtPath(ROOT))).get("loop", False))
    periodic = bool(authored_custom_data(prim).get("periodic", loop))
    per_loop = codes_per_loop(int(round(end - start)) + 1, loop)
    times = (np.asarray(samples, dtype=np.float64) - start) / per_loop
    if not counts:
        raise SceneError("the container has no outline", file=file, prim=CONTAINER, attribute="curveVertexCounts")
    loops = [_split(xy(attr.Get(Usd.TimeCode(code))), counts, file, CONTAINER, "points") for code in samples]
    if periodic and times[-1] >= 1.0 - KEY_TIME_TOLERANCE:
        times, loops = times[:-1], loops[:-1]
    if periodic and (times[0] < 0.0 or times[-1] >= 1.0):
        raise SceneError(
            f"a periodic container's samples must lie in one loop, time codes {start:g} .. {start + per_loop:g}",
            file=file,
            prim=CONTAINER,
            attribute="points",
        )
    keys = ContainerKeys(
        times=times,
        outer=np.stack([lp[0] for lp in loops]),
        holes=[np.stack([lp[h] for lp in loops]) for h in range(1, len(counts))],
        periodic=periodic,
    )
    return animated_container(keys)


def _read_element(prim: Usd.Prim, file: str, codes: list[float]) -> list[ElementFrame]:
    base = str(prim.GetPath())
    name = authored_custom_data(prim).get("elementName", prim.GetName())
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
            paths.append((color, _rotated(_read_curves(child, file, codes), child, file)))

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


def _rotated(per_code: list[list[np.ndarray]], prim: Usd.Prim, file: str) -> list[list[np.ndarray]]:
    """A path's loops as the path has them: where it takes its points from the Outline (customData
    outlineStart: each loop's start vertex on the Outline's), each loop from its own start on."""
    value = authored_custom_data(prim).get(OUTLINE_START)
    if value is None or not per_code:
        return per_code
    starts = [int(v) for v in value]
    sizes = [len(loop) for loop in per_code[0]]
    if len(starts) != len(sizes) or any(not 0 <= s < max(n, 1) for s, n in zip(starts, sizes)):
        raise SceneError(
            f"{len(starts)} start vertices {starts} for loops of {sizes} vertices",
            file=file,
            prim=str(prim.GetPath()),
            attribute=f"customData:{OUTLINE_START}",
        )
    return [[np.roll(loop, -s, axis=0) for loop, s in zip(loops, starts)] for loops in per_code]


def _read_fill(prim: Usd.Prim, file: str, codes: list[float]):
    mesh = UsdGeom.Mesh(prim)
    where = str(prim.GetPath())
    counts = _static_counts(mesh.GetFaceVertexCountsAttr(), file)
    if any(c != 3 for c in counts):
        raise SceneError(
            "the fill must be triangles: every face count 3", file=file, prim=where, attribute="faceVertexCounts"
        )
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
        return np.tile(np.asarray(FALLBACK_COLOR, dtype=np.float64), (count, 1))
    value = primvar.ComputeFlattened(Usd.TimeCode.EarliestTime())
    colors = np.asarray(value, dtype=np.float64).reshape(-1, 3)
    if len(colors) == count:
        return colors
    if len(colors) == 1:
        return np.tile(colors, (count, 1))
    raise SceneError(
        f"{len(colors)} colours for {count} {'faces' if count != 1 else 'curve set'}",
        file=file,
        prim=str(gprim.GetPath()),
        attribute="primvars:displayColor",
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
    """The attribute's (N, 2) xy value at every frame. Time samples may sit at any time codes (the
    writer puts them at slice times, between frames); the frames between them are linear between
    their neighbours, as USD interpolates them (the writer keeps a key wherever that would move a
    point by more than the provenance's keyTolerance), and held before the first and after the
    last. A value with no time samples holds for every frame."""
    where, name = str(attr.GetPrimPath()), attr.GetName()
    samples = attr.GetTimeSamples()
    if samples:
        keyed = [xy(attr.Get(Usd.TimeCode(s))) for s in samples]
        sizes = {len(v) for v in keyed}
        if len(sizes) > 1:
            raise SceneError(
                f"point counts {sorted(sizes)} across time samples, one count at every frame expected",
                file=file,
                prim=where,
                attribute=name,
            )
        positions = np.asarray(samples, dtype=np.float64) - float(codes[0])
        out = list(interpolate_keys(positions, np.stack(keyed), len(codes)))
    else:
        static = attr.Get(Usd.TimeCode.Default())
        if static is None:
            raise SceneError("has no value", file=file, prim=where, attribute=name)
        out = [xy(static)] * len(codes)
    sizes = {len(v) for v in out}
    expected = length if length is not None else len(out[0])
    if sizes != {expected}:
        raise SceneError(
            f"point counts {sorted(sizes)} across frames, expected {expected} at every frame",
            file=file,
            prim=where,
            attribute=name,
        )
    return out


def _split(points: np.ndarray, counts: list[int], file: str, prim: str, attribute: str) -> list[np.ndarray]:
    if sum(counts) != len(points):
        raise SceneError(
            f"{len(points)} points for curve vertex counts totalling {sum(counts)}",
            file=file,
            prim=prim,
            attribute=attribute,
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
        raise SceneError(f"not a USD file: {tf_message(exc)}", file=file) from None
    if layer is None:
        raise SceneError("not a USD file", file=file)
    try:
        return Usd.Stage.Open(layer)
    except Tf.ErrorException as exc:
        raise SceneError(f"cannot open the stage: {tf_message(exc)}", file=file) from None


# --------------------------------------------------------------------------------------------
# validation


def validate_stage_report(path) -> dict[str, list[str]]:
    """Run every registered OpenUSD validator (pxr.UsdValidation) on the stage at `path`, at every
    time code. Returns {"errors": [...], "warnings": [...], "infos": [...]}, each message one line:
    `site: message (validator.error)`. Any stage will do, a scene as well as a packed stage: it is
    opened from its file, so that references relative to it resolve."""
    from pxr import UsdValidation

    file = os.path.abspath(os.fspath(path))
    stage = open_file_stage(file)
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
        sites = ", ".join(site_name(s) for s in err.GetSites()) or file
        message = f"{sites}: {err.GetMessage()} ({err.GetIdentifier()})"
        report[key].append(message)
    return report


def validate_stage(path) -> list[str]:
    """The errors OpenUSD's validators find in the stage at `path`; empty when it is clean."""
    return validate_stage_report(path)["errors"]
