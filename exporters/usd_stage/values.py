"""Values between Python and USD: customData dictionaries, identifiers, points, extents, messages."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import PurePath

import numpy as np

from pxr import Sdf, Usd, Vt  # isort: skip

from apak_scene.names import unique_name
from exporters.usd_stage.layout import FALLBACK_COLOR


def site_name(site) -> str:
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
        out.append(unique_name(name, used, first_suffix=2))
    return out


def usd_dict(data: Mapping) -> dict:
    """A dict USD can hold as customData: str keys; str, int, float, bool, typed arrays and
    nested dicts as values. Numpy scalars become Python ones; None is left out; anything else
    is written as its JSON (or str) text."""
    out = {}
    for key, value in data.items():
        converted = usd_value(value)
        if converted is not None and str(key):
            out[str(key)] = converted
    return out


def usd_value(value):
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
        return usd_dict(value)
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
            if all(
                isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
                for v in items
            ):
                return Vt.DoubleArray([float(v) for v in items])
            if all(isinstance(v, str) for v in items):
                return Vt.StringArray(items)
        return as_text(value)
    return as_text(value)


def as_text(value) -> str:
    try:
        return json.dumps(value.tolist() if isinstance(value, np.ndarray) else value, default=str)
    except (TypeError, ValueError):
        return str(value)


def plain(value):
    """customData back as plain Python: dicts, lists, str, int, float, bool."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (str, bool, int, float)):
        return value
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    try:
        return [plain(v) for v in list(value)]
    except TypeError:
        return str(value)


def authored_custom_data(prim: Usd.Prim) -> dict:
    """The customData the layers author on the prim, without the schema's own (userDocBrief)."""
    merged: dict = {}
    for spec in reversed(prim.GetPrimStack()):
        merge_into(merged, dict(spec.customData))
    return merged


def merge_into(into: dict, data: Mapping) -> None:
    for key, value in data.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            merge_into(into[key], value)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value


def tool_version() -> str:
    try:
        from importlib.metadata import version

        return version("animationpak")
    except Exception:  # not installed: running from a checkout
        return "0.1.0+checkout"


def tf_message(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    last = lines[-1] if lines else str(exc)
    match = re.search(r": '(.*)'$", last)
    return match.group(1) if match else last


# --------------------------------------------------------------------------------------------
# geometry helpers


def xy(value) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64).reshape(-1, 3)
    return array[:, :2].copy()


def extent(points: np.ndarray, width: float) -> Vt.Vec3fArray:
    """The bounds of `points` (N, 3), padded by width / 2 (zeros for no points)."""
    return Vt.Vec3fArray.FromNumpy(_bounds(points, np.array([len(points)]), width)[0])


def _bounds(points: np.ndarray, sizes: np.ndarray, width: float) -> np.ndarray:
    """(K, 2, 3) float32: the padded bounds of each of K runs of `sizes` points end to end, zeros for an
    empty run. Min and max are exact, and float64 to float32 rounds as Vt's own conversion of a Python
    float does, so a run's bounds are the same bits whichever way they are asked for."""
    boxes = np.zeros((len(sizes), 2, 3), dtype=np.float32)
    full = sizes > 0
    if full.any():
        starts = (np.cumsum(sizes) - sizes)[full]
        pad = 0.5 * width
        boxes[full, 0] = (np.minimum.reduceat(points, starts, axis=0).astype(np.float64) - pad).astype(np.float32)
        boxes[full, 1] = (np.maximum.reduceat(points, starts, axis=0).astype(np.float64) + pad).astype(np.float32)
    return boxes


def set_point_samples(
    points_attr: Usd.Attribute,
    extent_attr: Usd.Attribute,
    per_code: Sequence[Sequence],
    codes: Sequence[float] | None,
    width: float,
    z: float = 0.0,
) -> None:
    """Points and their extents (padded by width / 2, as `extent`) at each time code of `codes`:
    per_code[k] is the loops (each (N, 2)) of code k, end to end at height z. `codes` None: one
    entry, the attributes' default values.

    Samples go straight into the attributes' layer in one change block: a Usd-level Set costs
    about 70 us of change processing, and a 500-frame Aquatic stage has 150,000 samples. Extents
    of every code come from one reduction."""
    xy = [[np.asarray(loop, dtype=np.float64).reshape(-1, 2) for loop in loops] for loops in per_code]
    sizes = np.array([sum(len(loop) for loop in loops) for loops in xy], dtype=np.int64)
    flat = np.concatenate([loop for loops in xy for loop in loops]) if sizes.sum() else np.zeros((0, 2))
    points = np.column_stack([flat, np.full(len(flat), z)]).astype(np.float32)
    boxes = _bounds(points, sizes, width)
    ends = np.cumsum(sizes)
    starts = ends - sizes
    if codes is None:
        points_attr.Set(Vt.Vec3fArray.FromNumpy(points))
        extent_attr.Set(Vt.Vec3fArray.FromNumpy(boxes[0]))
        return
    layer = points_attr.GetStage().GetEditTarget().GetLayer()
    points_path, extent_path = points_attr.GetPath(), extent_attr.GetPath()
    with Sdf.ChangeBlock():
        for k, code in enumerate(codes):
            layer.SetTimeSample(points_path, float(code), Vt.Vec3fArray.FromNumpy(points[starts[k] : ends[k]]))
            layer.SetTimeSample(extent_path, float(code), Vt.Vec3fArray.FromNumpy(boxes[k]))


def mean_fill_color(face_colors) -> np.ndarray:
    """An element's one colour, (3,) linear RGB: the mean of its fill's face colours (FALLBACK_COLOR
    for an empty fill), as its spacetime guide and its Fill's material show it."""
    colors = np.asarray(face_colors, dtype=np.float64).reshape(-1, 3)
    return colors.mean(axis=0) if len(colors) else np.asarray(FALLBACK_COLOR, dtype=np.float64)


def signed_mesh_area(points: np.ndarray, faces: np.ndarray) -> float:
    if not len(faces) or not len(points):
        return 0.0
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    return float(0.5 * np.sum((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])))
