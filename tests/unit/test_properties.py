"""Property tests: whatever the input, the importers give a valid result or a SceneError.

Random attribute values and types for the scene loader (options, element and guide
attributes, curve points with NaN, inf and huge values), random path data for the SVG
importer, random polygons for container validation, random small masks. Never another
exception type, and what loads satisfies the Scene's invariants. Bounded: a few dozen
examples each, no deadline (the machine is shared), well under a minute in all.
"""

from __future__ import annotations

import math
import os
import struct
import tempfile
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pxr import Sdf, Tf, Usd, Vt

import apak_scene  # noqa: F401  (registers the schema)
from apak_scene.errors import SceneError
from apak_scene.load import load_stage, option_attributes, signed_area
from apak_scene.mask_import import read_mask_container
from apak_scene.scene import Container, Element, Scene
from apak_scene.svg import read_svg_container, read_svg_element

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)

BASE = """#usda 1.0
(
    defaultPrim = "Scene"
    startTimeCode = 0
    endTimeCode = 10
)

def Xform "Scene" (
    prepend apiSchemas = ["ApakSceneAPI"]
)
{
    int apak:option:elementCount = 2
    int apak:option:slices = 4
    int apak:option:frames = 8

    def BasisCurves "Container" (
        prepend apiSchemas = ["ApakContainerAPI"]
    )
    {
        uniform token type = "linear"
        uniform token wrap = "periodic"
        int[] curveVertexCounts = [4]
        point3f[] points = [(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0)]
    }

    def Xform "Square" (
        prepend apiSchemas = ["ApakElementAPI"]
    )
    {
        def BasisCurves "body"
        {
            uniform token type = "linear"
            uniform token wrap = "periodic"
            int[] curveVertexCounts = [4]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        }
    }

    def Xform "Walker" (
        prepend apiSchemas = ["ApakElementAPI", "ApakGuideAPI"]
    )
    {
        float3[] apak:guide:targets = [(2, 2, 0), (8, 8, 1)]

        def BasisCurves "body"
        {
            uniform token type = "linear"
            uniform token wrap = "periodic"
            int[] curveVertexCounts = [3]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
        }
    }
}
"""


def base_stage() -> Usd.Stage:
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(BASE)
    return Usd.Stage.Open(layer)


def check_scene(scene: Scene) -> None:
    """The invariants a loaded Scene promises its readers."""
    assert isinstance(scene, Scene)
    c = scene.container
    assert isinstance(c, Container)
    assert c.outer.ndim == 2 and c.outer.shape[1] == 2 and len(c.outer) >= 3
    assert np.all(np.isfinite(c.outer))
    assert signed_area(c.outer) > 0
    for h in c.holes:
        assert np.all(np.isfinite(h)) and signed_area(h) < 0
    for e in [*scene.library, *(g.element for g in scene.guides)]:
        assert isinstance(e, Element) and e.paths
        for p in e.paths:
            for k in p.keys:
                assert 0.0 <= k.t <= 1.0
                for lp in k.loops:
                    assert lp.shape[1] == 2 and len(lp) >= 3 and np.all(np.isfinite(lp))
            assert np.all(np.isfinite(p.color))
    for g in scene.guides:
        assert g.targets[0, 2] == 0.0 and g.targets[-1, 2] == 1.0
        assert np.all(np.diff(g.targets[:, 2]) > 0)
    o = scene.options
    assert o.slices >= 1 and o.frames >= 1 and o.max_iterations >= 1
    for name in ("timestep", "velocity_cap", "initial_scale", "max_scale"):
        v = getattr(o, name)
        assert math.isfinite(v) and v > 0


def outcome(load) -> object:
    """Scene or SceneError; any other exception fails the property."""
    try:
        result = load()
    except SceneError as e:
        assert str(e).strip() and "\n" not in str(e)
        return e
    check_scene(result)
    return result


# --------------------------------------------------------------------------- scene loader

FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, 3.4e38, -3.4e38, 1e-45]),
)
INTS = st.one_of(st.integers(-(2**31), 2**31 - 1), st.sampled_from([0, 1, -1, 2, 100, 10**4, 10**5, 10**8]))
TEXT = st.text(max_size=12)
POINT = st.tuples(FLOATS, FLOATS, FLOATS)

# (USD type name, strategy for a value of that type)
TYPED_VALUES = st.one_of(
    st.tuples(st.just("int"), INTS),
    st.tuples(st.just("int64"), st.integers(-(2**63), 2**63 - 1)),
    st.tuples(st.just("double"), FLOATS),
    st.tuples(st.just("float"), FLOATS),
    st.tuples(st.just("half"), st.floats(-1000, 1000)),
    st.tuples(st.just("bool"), st.booleans()),
    st.tuples(st.just("string"), TEXT),
    st.tuples(st.just("token"), st.one_of(TEXT, st.sampled_from(["cpu", "cuda", "cuda:0", "random", "x", "none"]))),
    st.tuples(st.just("asset"), st.sampled_from(["", "mask.png", "/nonexistent/m.png"])),
    st.tuples(st.just("int[]"), st.lists(INTS, max_size=4)),
    st.tuples(st.just("float[]"), st.lists(FLOATS, max_size=4)),
    st.tuples(st.just("float3[]"), st.lists(POINT, max_size=4)),
    st.tuples(st.just("double3"), POINT),
)


def set_attribute(prim: Usd.Prim, name: str, type_name: str, value) -> None:
    """Author `value` as `type_name`, replacing any earlier opinion; skips values USD refuses."""
    if prim.HasAttribute(name):
        prim.RemoveProperty(name)
    attr = prim.CreateAttribute(name, Sdf.ValueTypeNames.Find(type_name))
    try:
        if type_name == "float3[]":
            value = Vt.Vec3fArray([tuple(float(c) for c in p) for p in value])
        elif type_name == "int[]":
            value = Vt.IntArray(value)
        elif type_name == "float[]":
            value = Vt.FloatArray(value)
        ok = attr.Set(value)
    except (Tf.ErrorException, OverflowError, TypeError, ValueError):
        ok = False
    assume(ok)


ELEMENT_ATTRS = [
    "apak:element:offset",
    "apak:element:weight",
    "apak:element:orientation",
    "apak:element:preferredAngle",
    "apak:element:torsion",
]
GUIDE_ATTRS = ["apak:guide:targets", "apak:guide:scales", "apak:guide:orientations"]


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(sorted(option_attributes())), TYPED_VALUES), min_size=1, max_size=4))
def test_random_options_load_or_refuse(changes):
    stage = base_stage()
    prim = stage.GetPrimAtPath("/Scene")
    for name, (type_name, value) in changes:
        set_attribute(prim, name, type_name, value)
    outcome(lambda: load_stage(stage, file="random_options.usda"))


@SETTINGS
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["/Scene/Square", "/Scene/Walker"]),
            st.sampled_from(ELEMENT_ATTRS + GUIDE_ATTRS),
            TYPED_VALUES,
        ),
        min_size=1,
        max_size=3,
    )
)
def test_random_element_and_guide_attributes_load_or_refuse(changes):
    stage = base_stage()
    for path, name, (type_name, value) in changes:
        set_attribute(stage.GetPrimAtPath(path), name, type_name, value)
    outcome(lambda: load_stage(stage, file="random_attributes.usda"))


CURVE_PRIMS = ["/Scene/Container", "/Scene/Square/body", "/Scene/Walker/body"]
CURVE_ATTRS = st.one_of(
    st.tuples(
        st.just("points"),
        st.sampled_from(["point3f[]", "float3[]", "double3[]", "string", "int[]"]),
        st.lists(POINT, max_size=8),
    ),
    st.tuples(
        st.just("curveVertexCounts"),
        st.sampled_from(["int[]", "float[]", "string"]),
        st.lists(st.integers(-3, 10), max_size=3),
    ),
    st.tuples(
        st.just("wrap"),
        st.sampled_from(["token", "string", "int"]),
        st.sampled_from(["periodic", "nonperiodic", "pinned", "", "x"]),
    ),
    st.tuples(st.just("type"), st.sampled_from(["token", "int"]), st.sampled_from(["linear", "cubic", ""])),
    st.tuples(
        st.just("primvars:displayColor"),
        st.sampled_from(["color3f[]", "float3[]", "string", "float"]),
        st.lists(POINT, max_size=2),
    ),
    st.tuples(st.sampled_from(["xformOp:translate", "xformOp:scale"]), st.sampled_from(["double3", "string"]), POINT),
)


def _coerce(type_name: str, value):
    """A value of the drawn shape made to fit the type, where it can be."""
    if type_name in ("string", "token"):
        return str(value)
    if type_name == "int":
        return 3 if not isinstance(value, int) else value
    if type_name == "float":
        return 1.0
    if type_name == "int[]":
        return Vt.IntArray([int(v) if isinstance(v, int) else 4 for v in value] if isinstance(value, list) else [4])
    if type_name == "float[]":
        return Vt.FloatArray(
            [float(v) if isinstance(v, (int, float)) else 1.0 for v in value] if isinstance(value, list) else [1.0]
        )
    if type_name in ("point3f[]", "float3[]", "double3[]", "color3f[]"):
        pts = value if isinstance(value, list) else [value]
        pts = [p if isinstance(p, tuple) else (1.0, 1.0, 1.0) for p in pts]
        cls = Vt.Vec3dArray if type_name == "double3[]" else Vt.Vec3fArray
        return cls([tuple(float(c) for c in p) for p in pts])
    if type_name == "double3":
        return tuple(float(c) for c in value) if isinstance(value, tuple) else (1.0, 1.0, 1.0)
    return value


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(CURVE_PRIMS), CURVE_ATTRS), min_size=1, max_size=3))
def test_random_curve_attributes_load_or_refuse(changes):
    stage = base_stage()
    for path, (name, type_name, value) in changes:
        prim = stage.GetPrimAtPath(path)
        if prim.HasAttribute(name):
            prim.RemoveProperty(name)
        attr = prim.CreateAttribute(name, Sdf.ValueTypeNames.Find(type_name))
        try:
            ok = attr.Set(_coerce(type_name, value))
        except (Tf.ErrorException, OverflowError, TypeError, ValueError):
            ok = False
        assume(ok)
        if name.startswith("xformOp:"):
            prim.CreateAttribute("xformOpOrder", Sdf.ValueTypeNames.TokenArray, variability=Sdf.VariabilityUniform).Set(
                [name]
            )
    outcome(lambda: load_stage(stage, file="random_curves.usda"))


# --------------------------------------------------------------------------- container validation

COORD = st.one_of(st.floats(-100, 100), st.sampled_from([0.0, 1e-12, 1e12, 1e30, float("nan"), float("inf")]))
LOOP = st.lists(st.tuples(COORD, COORD), min_size=0, max_size=9)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(st.lists(LOOP, min_size=1, max_size=3), st.sampled_from(["periodic", "nonperiodic"]))
def test_random_container_polygons_load_or_refuse(loops, wrap):
    stage = base_stage()
    curves = stage.GetPrimAtPath("/Scene/Container")
    curves.GetAttribute("curveVertexCounts").Set(Vt.IntArray([len(lp) for lp in loops]))
    pts = [(x, y, 0.0) for lp in loops for x, y in lp]
    curves.GetAttribute("points").Set(Vt.Vec3fArray(pts))
    curves.GetAttribute("wrap").Set(wrap)
    result = outcome(lambda: load_stage(stage, file="random_container.usda"))
    if isinstance(result, Scene):
        from shapely.geometry import Polygon

        outer = Polygon(result.container.outer)
        assert outer.is_valid and outer.area > 0
        for h in result.container.holes:
            assert outer.contains(Polygon(h))


# --------------------------------------------------------------------------- SVG path data

NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=32).map(lambda v: f"{v:g}"),
    st.integers(-1000, 1000).map(str),
    st.sampled_from(["1e308", "-1e308", "1e400", "1e-400", ".5", "-.5e3", "0", "1.5.5", "1e", "--1", "nan", "inf"]),
)
COMMANDS = st.sampled_from(list("MmLlHhVvCcSsQqTtAaZz"))
PATH_DATA = st.one_of(
    # Well-formed-looking: commands followed by a plausible count of numbers (flags too).
    st.lists(st.tuples(COMMANDS, st.lists(NUMBER_TEXT, max_size=8)), max_size=8).map(
        lambda cmds: " ".join(c + " " + " ".join(ns) for c, ns in cmds)
    ),
    # Anything made of path characters.
    st.text(alphabet="MmLlHhVvCcSsQqTtAaZz0123456789.-+eE ,\t\n", max_size=60),
)
_SVG_DIR = tempfile.mkdtemp(prefix="apak-svg-props-")


def _svg_file(body: str) -> str:
    path = os.path.join(_SVG_DIR, "drawing.svg")
    with open(path, "w") as f:
        f.write('<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">' + body + "</svg>")
    return path


@SETTINGS
@given(
    PATH_DATA,
    st.sampled_from(
        ["", 'transform="scale(1e200)"', 'transform="rotate(45 5 5) scale(-2 0.5)"', 'fill-rule="evenodd"']
    ),
)
def test_random_path_data_imports_or_refuses(d, extra):
    from xml.sax.saxutils import quoteattr

    path = _svg_file(f"<path d={quoteattr(d)} {extra}/>")
    for reader in (read_svg_element, read_svg_container):
        result = outcome_svg(lambda: reader(path))
        if isinstance(result, Element):
            for p in result.paths:
                for lp in p.rest_loops:
                    assert np.all(np.isfinite(lp)) and len(lp) >= 3
        elif isinstance(result, Container):
            assert np.all(np.isfinite(result.outer)) and signed_area(result.outer) > 0


def outcome_svg(read):
    try:
        return read()
    except SceneError as e:
        assert str(e).strip() and "\n" not in str(e)
        return e


@SETTINGS
@given(st.lists(st.tuples(COORD, COORD), min_size=0, max_size=10), st.sampled_from(["polygon", "polyline"]))
def test_random_svg_polygons_import_or_refuse(points, tag):
    text = " ".join(f"{x!r},{y!r}" for x, y in points).replace("nan", "NaN")
    path = _svg_file(f'<{tag} points="{text}"/>')
    for reader in (read_svg_element, read_svg_container):
        outcome_svg(lambda: reader(path))


LENGTH_TEXT = st.one_of(
    NUMBER_TEXT,
    NUMBER_TEXT.map(lambda v: v + "%"),
    NUMBER_TEXT.map(lambda v: v + "px"),
    st.sampled_from(["", "auto", "1e400mm", "-0", "3in"]),
)
TRANSFORM_TEXT = st.lists(
    st.tuples(
        st.sampled_from(["matrix", "translate", "scale", "rotate", "skewX", "skewY", "bogus"]),
        st.lists(NUMBER_TEXT, max_size=7),
    ),
    max_size=3,
).map(lambda ts: " ".join(f"{name}({' '.join(args)})" for name, args in ts))
SHAPE = st.one_of(
    st.builds(
        lambda x, y, w, h, rx: f'<rect x="{x}" y="{y}" width="{w}" height="{h}" rx="{rx}"',
        LENGTH_TEXT,
        LENGTH_TEXT,
        LENGTH_TEXT,
        LENGTH_TEXT,
        LENGTH_TEXT,
    ),
    st.builds(lambda cx, cy, r: f'<circle cx="{cx}" cy="{cy}" r="{r}"', LENGTH_TEXT, LENGTH_TEXT, LENGTH_TEXT),
    st.builds(lambda rx, ry: f'<ellipse cx="50" cy="50" rx="{rx}" ry="{ry}"', LENGTH_TEXT, LENGTH_TEXT),
    st.just('<path d="M10 10 L90 10 A 40 40 0 1 1 10 90 Z"'),
)


@SETTINGS
@given(
    st.lists(st.tuples(SHAPE, TRANSFORM_TEXT), min_size=1, max_size=3),
    st.sampled_from(
        ["", 'viewBox="0 0 10 10"', 'viewBox="-1e300 0 1e-300 5"', 'viewBox="0 0 100 50" preserveAspectRatio="none"']
    ),
)
def test_random_shapes_and_transforms_import_or_refuse(shapes, viewbox):
    from xml.sax.saxutils import quoteattr

    body = "".join(f"<g transform={quoteattr(t)}>{shape}/></g>" for shape, t in shapes)
    path = os.path.join(_SVG_DIR, "shapes.svg")
    with open(path, "w") as f:
        f.write(f'<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100" {viewbox}>{body}</svg>')
    for reader in (read_svg_element, read_svg_container):
        outcome_svg(lambda: reader(path))


# --------------------------------------------------------------------------- masks


def _png(values: np.ndarray) -> bytes:
    h, w = values.shape

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + bytes(row) for row in values.astype(np.uint8))
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(st.integers(1, 12), st.integers(1, 12), st.data(), st.floats(-1, 2))
def test_random_masks_trace_or_refuse(w, h, data, threshold):
    values = np.array(
        data.draw(st.lists(st.sampled_from([0, 0, 255, 255, 128, 7]), min_size=w * h, max_size=w * h)), dtype=np.uint8
    ).reshape(h, w)
    path = os.path.join(_SVG_DIR, "mask.png")
    with open(path, "wb") as f:
        f.write(_png(values))
    result = outcome_svg(lambda: read_mask_container(path, threshold=threshold))
    if isinstance(result, Container):
        assert np.all(np.isfinite(result.outer)) and signed_area(result.outer) > 0


@pytest.fixture(scope="module", autouse=True)
def _cleanup():
    yield
    import shutil

    shutil.rmtree(_SVG_DIR, ignore_errors=True)
