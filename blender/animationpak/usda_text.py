"""The apak scene as .usda text, written without any USD library.

Blender carries its own USD build, and usd-core's `pxr` must never be loaded beside it, so the
extension writes the scene schema (DESIGN.md, "The scene description") as plain text: a
`/Scene` Xform with `ApakSceneAPI` and the options, the container as a closed linear
`BasisCurves` with `ApakContainerAPI`, library elements under `/Scene/Library` and guided
elements under `/Scene/Guides`, each an Xform with `ApakElementAPI` whose `outline` child holds
its loops. Keys are time samples at Blender frame numbers: the stage's start and end time codes
are the scene's frame range, so the loader maps them to loop time t in [0, 1] as it does for any
scene. The same file packs from the command line (`apak pack FILE -o OUT.usda`).

Nothing here imports bpy: it takes plain numbers from capture.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Loops = list[list[tuple[float, float]]]  # closed loops of (x, y), no closing duplicate


@dataclass
class Outline:
    """An element's or the container's loops: one shape, or one per frame when keyframed."""

    frames: dict[int, Loops]  # frame -> loops; one entry when the outline does not change

    @property
    def counts(self) -> list[int]:
        return [len(loop) for loop in next(iter(self.frames.values()))]


@dataclass
class TransformSamples:
    """An element's own transform: a value per frame where animated, one frame where static,
    absent (empty) where the op is the identity throughout."""

    translate: dict[int, tuple[float, float]] = field(default_factory=dict)
    rotate_z: dict[int, float] = field(default_factory=dict)  # degrees
    scale: dict[int, tuple[float, float]] = field(default_factory=dict)


@dataclass
class ElementSpec:
    name: str  # a USD identifier, unique in the scene
    outline: Outline
    color: tuple[float, float, float] | None  # linear RGB; None: the loader's grey
    transform: TransformSamples


@dataclass
class SceneSpec:
    container: Outline
    library: list[ElementSpec]
    guides: list[ElementSpec]  # their translate samples are their targets
    frame_start: int
    frame_end: int
    frames_per_second: float
    meters_per_unit: float
    element_count: int
    seed: int
    source: str  # where the scene came from, for the file's doc string


def _num(v: float) -> str:
    return f"{float(v):.9g}"


def _quoted(text: str) -> str:
    """Text for inside a "..." string: a Windows path's backslashes and any quote would end or escape it."""
    return text.replace("\\", "/").replace('"', "'")


def _points(loops: Loops) -> str:
    return "[" + ", ".join(f"({_num(x)}, {_num(y)}, 0)" for loop in loops for x, y in loop) + "]"


def _samples(type_name: str, name: str, by_frame: dict[int, str], indent: str) -> list[str]:
    """One attribute: a default value for a single frame, time samples for several."""
    if len(by_frame) == 1:
        return [f"{indent}{type_name} {name} = {next(iter(by_frame.values()))}"]
    lines = [f"{indent}{type_name} {name}.timeSamples = {{"]
    lines += [f"{indent}    {frame}: {value}," for frame, value in sorted(by_frame.items())]
    lines.append(f"{indent}}}")
    return lines


def _curves(name: str, outline: Outline, color, api: str | None, indent: str) -> list[str]:
    head = f'{indent}def BasisCurves "{name}"'
    if api:
        head += f' (\n{indent}    prepend apiSchemas = ["{api}"]\n{indent})'
    inner = indent + "    "
    lines = [head, f"{indent}{{", f"{inner}int[] curveVertexCounts = [{', '.join(map(str, outline.counts))}]"]
    lines += _samples("point3f[]", "points", {f: _points(loops) for f, loops in outline.frames.items()}, inner)
    if color is not None:
        lines += [
            f"{inner}color3f[] primvars:displayColor = [({', '.join(_num(c) for c in color)})] (",
            f'{inner}    interpolation = "constant"',
            f"{inner})",
        ]
    lines += [f'{inner}uniform token type = "linear"', f'{inner}uniform token wrap = "periodic"', f"{indent}}}"]
    return lines


def _element(spec: ElementSpec, apis: list[str], indent: str) -> list[str]:
    inner = indent + "    "
    schemas = ", ".join(f'"{a}"' for a in apis)
    lines = [f'{indent}def Xform "{spec.name}" (', f"{inner}prepend apiSchemas = [{schemas}]", f"{indent})"]
    lines.append(f"{indent}{{")
    t, order = spec.transform, []
    if t.translate:
        by_frame = {f: f"({_num(x)}, {_num(y)}, 0)" for f, (x, y) in t.translate.items()}
        lines += _samples("double3", "xformOp:translate", by_frame, inner)
        order.append("xformOp:translate")
    if t.rotate_z:
        lines += _samples("double", "xformOp:rotateZ", {f: _num(a) for f, a in t.rotate_z.items()}, inner)
        order.append("xformOp:rotateZ")
    if t.scale:
        by_frame = {f: f"({_num(x)}, {_num(y)}, 1)" for f, (x, y) in t.scale.items()}
        lines += _samples("double3", "xformOp:scale", by_frame, inner)
        order.append("xformOp:scale")
    if order:
        quoted = ", ".join(f'"{o}"' for o in order)
        lines += [f"{inner}uniform token[] xformOpOrder = [{quoted}]", ""]
    lines += _curves("outline", spec.outline, spec.color, None, inner)
    lines.append(f"{indent}}}")
    return lines


def scene_text(spec: SceneSpec) -> str:
    """The whole .usda file."""
    lines = [
        "#usda 1.0",
        "(",
        '    defaultPrim = "Scene"',
        f'    doc = "AnimationPak scene written by the Blender extension from {_quoted(spec.source)}"',
        f"    endTimeCode = {spec.frame_end}",
        f"    metersPerUnit = {_num(spec.meters_per_unit)}",
        f"    startTimeCode = {spec.frame_start}",
        f"    timeCodesPerSecond = {_num(spec.frames_per_second)}",
        '    upAxis = "Z"',
        ")",
        "",
        'def Xform "Scene" (',
        '    prepend apiSchemas = ["ApakSceneAPI"]',
        ")",
        "{",
        f"    uniform int apak:option:elementCount = {spec.element_count}",
        f"    uniform int apak:option:seed = {spec.seed}",
        "",
    ]
    lines += _curves("Container", spec.container, None, "ApakContainerAPI", "    ")
    for scope, elements, apis in (
        ("Library", spec.library, ["ApakElementAPI"]),
        ("Guides", spec.guides, ["ApakElementAPI", "ApakGuideAPI"]),
    ):
        if not elements:
            continue
        lines += ["", f'    def Scope "{scope}"', "    {"]
        for k, element in enumerate(elements):
            if k:
                lines.append("")
            lines += _element(element, apis, "        ")
        lines.append("    }")
    lines += ["}", ""]
    return "\n".join(lines)


def usd_identifier(name: str, taken: set[str]) -> str:
    """A prim name for a Blender object name: letters, digits and _, not starting with a digit,
    made unique against `taken` (which it joins)."""
    ident = "".join(c if c.isascii() and (c.isalnum() or c == "_") else "_" for c in name) or "element"
    if ident[0].isdigit():
        ident = "_" + ident
    unique, n = ident, 1
    while unique in taken:
        unique, n = f"{ident}_{n}", n + 1
    taken.add(unique)
    return unique
