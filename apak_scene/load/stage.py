"""Opening a USD file as a stage, and what every reader of the stage shares.

Opening turns each way a file can fail (missing, a folder, unreadable, not USD, corrupt,
broken composition) into one `SceneError` line. `LoadContext` carries the stage, the file
errors name and the stage's time range to the per-kind readers.

Time: stage time code c maps to t = (c - start) / (end - start) with the stage's
startTimeCode and endTimeCode; samples outside [start, end] are clamped: the animation
is cut at the range ends (the value USD interpolates there becomes the end key). Time
samples need a range with end > start. The start and end time codes are finite.

Units and axis: the artwork is read in the stage's own units, whatever its metersPerUnit (finite
and positive), and its xy as the drawing plane, whether the stage says upAxis "Z" (the project's
convention) or "Y" (USD's fallback): the scene keeps both for the packed stage to report.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from pxr import Sdf, Tf, Usd, UsdGeom

from ..errors import SceneError
from .schema import schema_properties


def tf_message(exc: Exception) -> str:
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


class QuietStderr:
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
        with QuietStderr():
            stage = Usd.Stage.Open(path)
    except Tf.ErrorException as e:
        raise SceneError(f"not a readable USD file: {tf_message(e)}", file=path) from None
    except Exception as e:  # pxr raises a few other types for corrupt crate files
        raise SceneError(f"not a readable USD file: {e}", file=path) from None
    if stage is None:
        raise SceneError("not a readable USD file", file=path)
    return stage


def check_composition(stage: Usd.Stage, file: str) -> None:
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


@dataclass(frozen=True)
class LoadContext:
    """One stage being loaded: what the per-kind readers share."""

    stage: Usd.Stage
    file: str  # the file every error names
    properties: Mapping[str, str]  # every apak: property name -> the schema that defines it
    start: float  # startTimeCode
    end: float  # endTimeCode
    has_range: bool  # an authored time range with end > start: time samples are usable
    time_codes_per_second: float  # the stage's rate (USD's fallback, 24, where it authors none)
    has_rate: bool  # the stage authors timeCodesPerSecond (or framesPerSecond, which USD then uses)

    @classmethod
    def of(cls, stage: Usd.Stage, file: str) -> LoadContext:
        properties = MappingProxyType(schema_properties())
        start = float(stage.GetStartTimeCode())
        end = float(stage.GetEndTimeCode())
        rate = float(stage.GetTimeCodesPerSecond())
        for name, code in (("startTimeCode", start), ("endTimeCode", end), ("timeCodesPerSecond", rate)):
            if not math.isfinite(code):
                raise SceneError(f"must be finite, got {code}", file=file, prim="/", attribute=name)
        if rate <= 0:
            raise SceneError(f"must be > 0, got {rate:g}", file=file, prim="/", attribute="timeCodesPerSecond")
        has_range = stage.HasAuthoredTimeCodeRange() and end > start
        has_rate = stage.HasAuthoredMetadata("timeCodesPerSecond") or stage.HasAuthoredMetadata("framesPerSecond")
        return cls(stage, file, properties, start, end, has_range, rate, has_rate)

    def error(self, msg: str, prim=None, attribute: str = "") -> SceneError:
        """The one-line error naming this file, `prim` (a prim or a path) and `attribute`."""
        p = str(prim.GetPath()) if isinstance(prim, Usd.Prim) else (str(prim) if prim else "")
        return SceneError(msg, file=self.file, prim=p, attribute=attribute)

    def animation_time(self, code: float) -> float:
        """Animation time t in [0, 1] of a stage time code."""
        return (code - self.start) / (self.end - self.start)

    def sample_codes(self, attr: Usd.Attribute, prim) -> list[float] | None:
        """Time codes to read keys at, within [start, end]; None if not time-sampled."""
        times = list(attr.GetTimeSamples())
        if not times:
            return None
        if not self.has_range:
            raise self.error(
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


# The axes the loader reads artwork under: it lies in xy either way (see the module docstring).
UP_AXES = ("Y", "Z")


def stage_metadata(ctx: LoadContext) -> dict:
    """The Scene's metersPerUnit, upAxis and timeCodesPerSecond fields, and which of them the stage
    authors; SceneError on a linear scale that is not a positive number or an axis USD does not know."""
    stage = ctx.stage
    meters = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not (math.isfinite(meters) and meters > 0):
        raise ctx.error(f"must be a positive number of meters, got {meters:g}", "/", "metersPerUnit")
    axis = str(UsdGeom.GetStageUpAxis(stage))
    if axis not in UP_AXES:
        raise ctx.error(f"must be one of {', '.join(UP_AXES)}, got {axis!r}", "/", "upAxis")
    authored = {name for name in ("metersPerUnit", "upAxis") if stage.HasAuthoredMetadata(name)}
    if ctx.has_rate:
        authored.add("timeCodesPerSecond")
    return dict(
        meters_per_unit=meters,
        up_axis=axis,
        time_codes_per_second=ctx.time_codes_per_second,
        authored_metadata=frozenset(authored),
    )
