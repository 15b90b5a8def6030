"""Pass or fail of a report: the bounds of `apak check --fail-on`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType

# name -> (what it bounds, "max" for an upper bound, "min" for a lower one)
BOUNDS = MappingProxyType(
    {
        "crossing": ("max over frames of the crossing figure", "max"),
        "crossing_frames": ("number of frames whose crossing is over its threshold", "max"),
        "overlap": ("max over frames of the overlap (share of the container)", "max"),
        "containment": ("max over frames of the containment figure", "max"),
        "outside": (
            "max over frames and elements of the share of an element's area outside its frame's container",
            "max",
        ),
        "size": ("median size steadiness over elements", "max"),
        "size_max": ("max size steadiness over elements", "max"),
        "coverage": ("mean coverage (a lower bound)", "min"),
    }
)


def parse_bounds(text: str) -> dict[str, float]:
    """NAME=BOUND[,NAME=BOUND...] (names: `BOUNDS`) as {name: bound}; ValueError with a
    one-line reason for an empty item, a missing '=', an unknown or repeated name, or a bound
    that is not a finite number."""
    bounds: dict[str, float] = {}
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            raise ValueError(f"an empty item in {text!r}; give NAME=BOUND[,NAME=BOUND...]")
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep:
            raise ValueError(f"{item!r} has no '='; give NAME=BOUND")
        if name not in BOUNDS:
            raise ValueError(f"unknown bound {name!r}; known: {', '.join(BOUNDS)}")
        if name in bounds:
            raise ValueError(f"bound {name!r} is given twice")
        try:
            bound = float(value)
        except ValueError:
            raise ValueError(f"{name}: bound {value!r} is not a number") from None
        if not math.isfinite(bound):
            raise ValueError(f"{name}: bound {value!r} is not a finite number")
        bounds[name] = bound
    return bounds


def _extreme_frame(values: Sequence, lowest: bool = False) -> int | None:
    """The first frame of the largest (or the lowest) value; None when there is none."""
    measured = [v for v in values if v is not None]
    if not measured:
        return None
    target = min(measured) if lowest else max(measured)
    return next(k for k, v in enumerate(values) if v == target)


def _frame_text(report: dict, k: int | None) -> str:
    return "" if k is None else f"frame {k}, t = {report['times'][k]:.4g}"


def _measure(report: dict, name: str) -> tuple[float | None, str]:
    """The report's figure a bound of `name` judges, and where it is worst (text)."""
    if name in ("crossing", "crossing_frames"):
        section = report["crossing"]
        worst = section["worst"]
        where = "" if worst is None else f"{_frame_text(report, worst['frame'])}, pair {worst['a']} / {worst['b']}"
        if name == "crossing_frames":
            shown = ", ".join(str(k) for k in section["frames_over_list"][:10])
            more = ", ..." if section["frames_over"] > 10 else ""
            return float(section["frames_over"]), (f"frames {shown}{more}; worst {where}" if shown else "")
        return section["max"], where
    if name == "overlap":
        section = report["overlap"]
        k = _extreme_frame(section["per_frame"])
        pairs = section["pairs_per_frame"][k] if k is not None else []
        pair = max(pairs, key=lambda p: p["area"]) if pairs else None
        return section["max"], _frame_text(report, k) + (f", largest pair {pair['a']} / {pair['b']}" if pair else "")
    if name == "containment":
        section = report["containment"]
        worst = section["worst_element"]
        where = "" if worst is None else f"{_frame_text(report, worst['frame'])}, element {worst['name']}"
        return section["max"], where
    if name == "outside":
        section = report["outside"]
        worst = section["worst"]
        where = "" if worst is None else f"{_frame_text(report, worst['frame'])}, element {worst['name']}"
        return section["max"], where
    if name in ("size", "size_max"):
        section = report["size_steadiness"]
        worst = section["worst"]
        return section["median" if name == "size" else "max"], "" if worst is None else f"element {worst}"
    section = report["coverage"]
    return section["mean"], f"lowest at {_frame_text(report, _extreme_frame(section['per_frame'], lowest=True))}"


def broken_bounds(report: dict, bounds: Mapping[str, float]) -> list[dict]:
    """The bounds of `parse_bounds` the report breaks, in the order given: [{name, value, bound,
    kind ("max" | "min"), where}]. An upper bound is broken when the figure is above it, a lower
    one when below; a figure that could not be measured (None) breaks its bound."""
    out = []
    for name, bound in bounds.items():
        kind = BOUNDS[name][1]
        value, where = _measure(report, name)
        broken = value is None or (value > bound if kind == "max" else value < bound)
        if broken:
            out.append({"name": name, "value": value, "bound": float(bound), "kind": kind, "where": where})
    return out
