"""Scene options given on the command line: `--set NAME=VALUE` (pack, import-svg) and
`--set NAME=V1,V2,...` (sweep), and the named presets of `apak pack --preset`.

NAME is a scene option's attribute name without its namespace, as the schema spells it
(`kTime`, `growthRate`, `slices`, `elementCount`, `seed`, ...); `apak:force:kTime` is accepted
too. Values are parsed with the option's type. An unknown name or a value of the wrong type
raises SceneError, the loader's one-line error, before any work starts.
"""

from __future__ import annotations

import difflib
import math

from apak_scene.errors import SceneError
from apak_scene.scene import Options

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}

# `apak pack --preset NAME`: options laid over the scene's own, under any --set (which wins).
# "final" is the scene as authored. "draft" is a first look: few slices, fast growth and a short
# run, every output still written at the scene's own frame count (in-between frames come from the
# slices as always). "paper" is the paper's route: the authors' values of the options whose
# defaults here differ from theirs (README, "Defaults").
PRESETS: dict[str, dict] = {
    "final": {},
    "paper": dict(
        growth_rate=0.01,
        coarse_slices=0,
        boundary_sampling="even",
        outline_probes=0,
        max_slice_drift=0.0,
        k_boundary=10.0,
        stall_window=0,
        time_probes=0,
    ),
    "draft": dict(
        slices=8,
        coarse_slices=0,
        growth_rate=0.5,
        max_iterations=400,
        stall_window=100,
        outline_probes=0,
        time_probes=1,
    ),
}


def _attribute_names() -> dict[str, str]:
    """Attribute name without namespace (`kTime`) -> Options field (`k_time`)."""
    from apak_scene.load import option_attributes

    return {full.split(":")[-1]: fname for full, fname in option_attributes().items()}


def attribute_name(field_name: str) -> str:
    """Options field (`k_time`) -> the schema's attribute name without namespace (`kTime`)."""
    for name, fname in _attribute_names().items():
        if fname == field_name:
            return name
    raise SceneError(f"{field_name} is not a scene option")


def _parse_value(text: str, kind: type, name: str):
    t = text.strip()
    if not t:
        raise SceneError(f"--set {name}: empty value")
    if kind is bool:
        if t.lower() in _TRUE:
            return True
        if t.lower() in _FALSE:
            return False
        raise SceneError(f"--set {name}: {t!r} is not a bool (true or false)")
    if kind is int:
        try:
            return int(t)
        except ValueError:
            raise SceneError(f"--set {name}: {t!r} is not an integer") from None
    if kind is float:
        try:
            v = float(t)
        except ValueError:
            raise SceneError(f"--set {name}: {t!r} is not a number") from None
        if not math.isfinite(v):
            raise SceneError(f"--set {name}: {t!r} is not finite")
        return v
    return t


def parse_set(text: str) -> tuple[str, list]:
    """`"kTime=0.002,0.00002"` -> `("k_time", [0.002, 2e-05])`; repeated values are dropped."""
    if "=" not in text:
        raise SceneError(f"--set {text}: expected NAME=V1,V2,...")
    name, _, values = text.partition("=")
    name = name.strip().split(":")[-1]
    names = _attribute_names()
    if name not in names:
        close = difflib.get_close_matches(name, list(names), n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise SceneError(f"--set {name}: not a scene option{hint}; options are " + ", ".join(sorted(names)))
    field_name = names[name]
    kind = type(getattr(Options(), field_name))
    parsed: list = []
    for v in values.split(","):
        value = _parse_value(v, kind, name)
        if value not in parsed:
            parsed.append(value)
    return field_name, parsed


def parse_overrides(texts: list[str] | None) -> dict:
    """`["growthRate=0.2", "kBoundary=40"]` -> `{"growth_rate": 0.2, "k_boundary": 40.0}`: one value
    per option, each option once (the form pack and import-svg take)."""
    overrides: dict = {}
    for text in texts or []:
        field_name, values = parse_set(text)
        name = attribute_name(field_name)
        if len(values) != 1:
            raise SceneError(f"--set {name}: one value here ({text!r}); a list of values is for apak sweep")
        if field_name in overrides:
            raise SceneError(f"--set {name}: given twice")
        overrides[field_name] = values[0]
    return overrides


def preset_overrides(preset: str, scene_options: Options) -> dict:
    """The options a preset sets on a scene with `scene_options`; a draft never asks for more
    slices than the scene has."""
    if preset not in PRESETS:
        raise SceneError(f"--preset {preset}: not a preset; presets are " + ", ".join(PRESETS))
    values = dict(PRESETS[preset])
    if "slices" in values:
        values["slices"] = min(values["slices"], scene_options.slices)
    return values
