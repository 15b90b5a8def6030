"""Plain JSON figures of the report, and the provenance values the metrics read."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence

import numpy as np


def _f(value) -> float | None:
    """A plain float, None for anything not finite."""
    if value is None:
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def _stats(values: Sequence) -> dict:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not vals:
        return {"mean": None, "min": None, "max": None}
    return {"mean": float(np.mean(vals)), "min": float(np.min(vals)), "max": float(np.max(vals))}


def _summary(per_frame: Sequence) -> dict:
    return {"per_frame": [_f(v) for v in per_frame], **_stats(per_frame)}


def _as_array(value, dtype=np.float64) -> np.ndarray:
    """Provenance values come back from USD customData as lists, or as JSON text for nested lists."""
    if isinstance(value, str):
        value = json.loads(value)
    return np.asarray(value, dtype=dtype)


def _provenance_mapping(info: Mapping | None, key: str) -> Mapping:
    """info["provenance"][key] as a mapping (decoded when USD customData kept it as JSON text);
    {} when it is missing or not a mapping."""
    provenance = (info or {}).get("provenance") or {}
    value = provenance.get(key)
    if isinstance(value, str):
        value = json.loads(value)
    return value if isinstance(value, Mapping) else {}
