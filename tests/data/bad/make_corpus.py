"""Writes the bad-input corpus beside this script, and manifest.json describing it.

    .venv/bin/python tests/data/bad/make_corpus.py

The files are committed; this script documents how each was made and remakes them
(byte for byte: the random bytes are seeded). tests/e2e/test_bad_inputs.py runs every file
named in manifest.json through the real `apak` command line and checks the one-line
error it ends in. Manifest entries:

    "usd/nan_points.usda": {
        "command": ["validate", "{file}"],      # argv after `apak`
        "expect": "NaN or infinite",            # a fragment of the error line
        "prim": "/Scene/Container",             # optional: the line must name it
        "attribute": "points"                   # optional: likewise
    }

Placeholders in "command": {file} the corpus file, {good} the good/ folder (valid inputs
that go with a bad one), {out} an empty output folder the test creates.
"""

from __future__ import annotations

import json
import os
import random
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))

VALIDATE = ["validate", "{file}"]
STATS = ["stats", "{file}"]
PACK = ["pack", "{file}", "-o", "{out}/packed.usda", "--quiet"]
SVG_ELEMENT = ["import-svg", "{file}", "--container", "{good}/container.svg", "-o", "{out}/scene.usda"]
SVG_CONTAINER = ["import-svg", "{good}/element.svg", "--container", "{file}", "-o", "{out}/scene.usda"]

# --------------------------------------------------------------------------- USD

SETTINGS = """    int apak:option:elementCount = 2
    int apak:option:slices = 4
    int apak:option:frames = 8
    int apak:option:maxIterations = 20
"""
CONTAINER_CURVES = """        uniform token type = "linear"
        uniform token wrap = "periodic"
        int[] curveVertexCounts = [4]
        point3f[] points = [(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0)]
"""
ELEMENT_BODY = """            uniform token type = "linear"
            uniform token wrap = "periodic"
            int[] curveVertexCounts = [4]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
"""


def scene(
    settings=SETTINGS,
    container=CONTAINER_CURVES,
    element_meta="",
    element_attrs="",
    body=ELEMENT_BODY,
    layer_meta="",
    extra="",
    element_api='"ApakElementAPI"',
    scene_api='"ApakSceneAPI"',
    artwork=True,
):
    """A small valid scene (a square container, one square element), with parts replaced."""
    artwork_text = (
        f"""
        def BasisCurves "body"
        {{
{body}        }}
"""
        if artwork
        else ""
    )
    return f"""#usda 1.0
(
    defaultPrim = "Scene"
{layer_meta})

def Xform "Scene" (
    prepend apiSchemas = [{scene_api}]
)
{{
{settings}
    def BasisCurves "Container" (
        prepend apiSchemas = ["ApakContainerAPI"]
    )
    {{
{container}    }}

    def Xform "Square" (
        prepend apiSchemas = [{element_api}]
{element_meta}    )
    {{
{element_attrs}{artwork_text}    }}
{extra}}}
"""


GUIDE_API = '"ApakElementAPI", "ApakGuideAPI"'


def container_points(counts, points):
    return CONTAINER_CURVES.replace("int[] curveVertexCounts = [4]", f"int[] curveVertexCounts = {counts}").replace(
        "point3f[] points = [(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0)]", f"point3f[] points = {points}"
    )


def case_adder(cases: dict, prefix: str):
    """add(name, content, command, expect, prim=None, attribute=None): one corpus case into `cases`."""

    def add(name, content, command, expect, prim=None, attribute=None):
        entry = {"command": command, "expect": expect}
        if prim:
            entry["prim"] = prim
        if attribute:
            entry["attribute"] = attribute
        cases[prefix + name] = (content, entry)

    return add


def usd_cases(rnd: random.Random):
    base = scene()
    c = {}

    add = case_adder(c, "usd/")

    # Not USD at all, or broken files.
    add("not_usd.usda", b"This is a plain text note, not a USD layer.\n", VALIDATE, "not a readable USD file")
    add("empty.usda", b"", VALIDATE, "not a readable USD file")
    add("truncated.usda", base.encode()[:420], STATS, "not a readable USD file")
    add("binary_garbage.usda", bytes(rnd.randrange(256) for _ in range(512)), VALIDATE, "not a readable USD file")
    add("binary_garbage.usdc", bytes(rnd.randrange(256) for _ in range(512)), PACK, "not a readable USD file")
    crate = _crate_bytes(base)
    add("truncated.usdc", crate[: len(crate) // 2], VALIDATE, "not a readable USD file")
    add(
        "usdc_header_then_garbage.usdc",
        crate[:16] + bytes(rnd.randrange(256) for _ in range(400)),
        STATS,
        "not a readable USD file",
    )

    # Composition holes.
    add(
        "missing_reference.usda",
        scene(element_meta="        prepend references = @./no_such_library.usda@</Library/Square>\n", artwork=False),
        VALIDATE,
        "no_such_library.usda",
        prim="/Scene/Square",
        attribute="references",
    )
    add(
        "missing_sublayer.usda",
        scene(layer_meta="    subLayers = [@./no_such_layer.usda@]\n"),
        PACK,
        "sublayer @./no_such_layer.usda@ not found",
        attribute="subLayers",
    )

    # Wrong attribute types.
    add(
        "wrong_type_option.usda",
        scene(settings=SETTINGS.replace("int apak:option:slices = 4", 'string apak:option:slices = "many"')),
        VALIDATE,
        "has type string, expected int",
        prim="/Scene",
        attribute="apak:option:slices",
    )
    add(
        "wrong_type_option_double.usda",
        scene(settings=SETTINGS + "    int apak:option:timestep = 1\n"),
        STATS,
        "has type int, expected double",
        prim="/Scene",
        attribute="apak:option:timestep",
    )
    add(
        "wrong_type_points.usda",
        scene(
            container=CONTAINER_CURVES.replace(
                "point3f[] points = [(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0)]",
                'string points = "0 0 10 0 10 10"',
            )
        ),
        PACK,
        "has type string, expected point3f[]",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "wrong_type_counts.usda",
        scene(container=CONTAINER_CURVES.replace("int[] curveVertexCounts = [4]", "float[] curveVertexCounts = [4.5]")),
        VALIDATE,
        "has type float[], expected int[]",
        prim="/Scene/Container",
        attribute="curveVertexCounts",
    )
    add(
        "wrong_type_xform.usda",
        scene(
            element_attrs='        string xformOp:translate = "left"\n'
            '        uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        ),
        VALIDATE,
        "has type string, expected double3",
        prim="/Scene/Square",
        attribute="xformOp:translate",
    )
    add(
        "wrong_type_color.usda",
        scene(body=ELEMENT_BODY + '            string primvars:displayColor = "red"\n'),
        VALIDATE,
        "has type string, expected color3f[]",
        prim="/Scene/Square/body",
        attribute="primvars:displayColor",
    )
    add(
        "wrong_type_targets.usda",
        scene(element_api=GUIDE_API, element_attrs="        float[] apak:guide:targets = [1, 1, 0, 2, 2, 1]\n"),
        VALIDATE,
        "has type float[], expected float3[]",
        prim="/Scene/Square",
        attribute="apak:guide:targets",
    )
    add(
        "wrong_type_loop_to.usda",
        scene(
            element_api=GUIDE_API,
            element_attrs=(
                "        float3[] apak:guide:targets = [(1, 1, 0), (2, 2, 1)]\n        int apak:guide:loopTo = 3\n"
            ),
        ),
        VALIDATE,
        "must be a relationship",
        prim="/Scene/Square",
        attribute="apak:guide:loopTo",
    )
    add(
        "wrong_type_curve_type.usda",
        scene(container=CONTAINER_CURVES.replace('uniform token type = "linear"', "int type = 1")),
        VALIDATE,
        "has type int, expected token",
        prim="/Scene/Container",
        attribute="type",
    )

    # NaN and infinity.
    add(
        "nan_option.usda",
        scene(settings=SETTINGS + "    double apak:option:timestep = nan\n"),
        PACK,
        "must be finite, got nan",
        prim="/Scene",
        attribute="apak:option:timestep",
    )
    add(
        "inf_force.usda",
        scene(settings=SETTINGS + "    double apak:force:kRepulsion = inf\n"),
        VALIDATE,
        "must be finite, got inf",
        prim="/Scene",
        attribute="apak:force:kRepulsion",
    )
    add(
        "nan_container_points.usda",
        scene(container=container_points("[4]", "[(0, 0, 0), (nan, 0, 0), (10, 10, 0), (0, 10, 0)]")),
        VALIDATE,
        "NaN or infinite coordinates",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "huge_coordinates.usda",
        scene(body=ELEMENT_BODY.replace("(1, 1, 0)", "(1e30, 1, 0)")),
        VALIDATE,
        "beyond 1e+09 in magnitude",
        prim="/Scene/Square/body",
        attribute="points",
    )
    add(
        "huge_scale_transform.usda",
        scene(
            container="        double3 xformOp:scale = (1e300, 1e300, 1)\n"
            '        uniform token[] xformOpOrder = ["xformOp:scale"]\n' + CONTAINER_CURVES
        ),
        VALIDATE,
        "beyond 1e+09 in magnitude after its transform",
        prim="/Scene/Container",
        attribute="xformOpOrder",
    )
    add(
        "inf_element_points.usda",
        scene(body=ELEMENT_BODY.replace("(1, 0, 0)", "(inf, 0, 0)")),
        STATS,
        "NaN or infinite coordinates",
        prim="/Scene/Square/body",
        attribute="points",
    )
    add(
        "nan_targets.usda",
        scene(element_api=GUIDE_API, element_attrs="        float3[] apak:guide:targets = [(1, 1, 0), (nan, 2, 1)]\n"),
        VALIDATE,
        "NaN or infinite",
        prim="/Scene/Square",
        attribute="apak:guide:targets",
    )
    add(
        "nan_translate.usda",
        scene(
            element_attrs="        double3 xformOp:translate = (nan, 0, 0)\n"
            '        uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        ),
        VALIDATE,
        "NaN or infinite",
        prim="/Scene/Square",
        attribute="xformOp:translate",
    )
    add(
        "inf_container_scale.usda",
        scene(
            container="        double3 xformOp:scale = (inf, 1, 1)\n"
            '        uniform token[] xformOpOrder = ["xformOp:scale"]\n' + CONTAINER_CURVES
        ),
        VALIDATE,
        "NaN or infinite transform",
        prim="/Scene/Container",
        attribute="xformOpOrder",
    )
    add(
        "inf_end_time_code.usda",
        scene(layer_meta="    startTimeCode = 0\n    endTimeCode = inf\n"),
        VALIDATE,
        "must be finite",
        attribute="endTimeCode",
    )

    # Empty arrays and missing parts.
    add(
        "empty_points.usda",
        scene(container=container_points("[4]", "[]")),
        VALIDATE,
        "has 0 points, but curveVertexCounts adds up to 4",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "empty_counts.usda",
        scene(container=container_points("[]", "[(0, 0, 0), (10, 0, 0), (10, 10, 0)]")),
        VALIDATE,
        "has no curves",
        prim="/Scene/Container",
        attribute="curveVertexCounts",
    )
    add(
        "empty_targets.usda",
        scene(element_api=GUIDE_API, element_attrs="        float3[] apak:guide:targets = []\n"),
        VALIDATE,
        "needs targets",
        prim="/Scene/Square",
        attribute="apak:guide:targets",
    )
    add("no_artwork.usda", scene(artwork=False), VALIDATE, "element has no artwork", prim="/Scene/Square")
    add("no_container.usda", scene().replace('"ApakContainerAPI"', '"MaterialBindingAPI"'), PACK, "no container")

    # Huge counts: refused from the options alone, with a memory estimate.
    add(
        "huge_slices.usda",
        scene(settings=SETTINGS.replace("slices = 4", "slices = 100000000")),
        PACK,
        "100000000 slices would need about",
        prim="/Scene",
        attribute="apak:option:slices",
    )
    add(
        "huge_frames.usda",
        scene(settings=SETTINGS.replace("frames = 8", "frames = 1000000000")),
        PACK,
        "1000000000 frames would need about",
        prim="/Scene",
        attribute="apak:option:frames",
    )
    add(
        "huge_element_budget.usda",
        scene(
            settings=SETTINGS.replace("elementCount = 2", "elementCount = 100000").replace(
                "slices = 4", "slices = 10000"
            )
        ),
        STATS,
        "GiB; the limit is",
        prim="/Scene",
        attribute="apak:option:slices",
    )
    add(
        "int_overflow.usda",
        scene(settings=SETTINGS.replace("slices = 4", "slices = 10000000000")),
        VALIDATE,
        "not a readable USD file",
    )

    # Containers.
    add(
        "container_open.usda",
        scene(container=CONTAINER_CURVES.replace('"periodic"', '"nonperiodic"')),
        VALIDATE,
        "curve 0 is open",
        prim="/Scene/Container",
        attribute="wrap",
    )
    add(
        "container_self_intersecting.usda",
        scene(container=container_points("[4]", "[(0, 0, 0), (10, 10, 0), (10, 0, 0), (0, 10, 0)]")),
        PACK,
        "self-intersecting",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "container_zero_area.usda",
        scene(container=container_points("[4]", "[(0, 0, 0), (5, 0, 0), (10, 0, 0), (2, 0, 0)]")),
        VALIDATE,
        "has zero area",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "container_hole_outside.usda",
        scene(
            container=container_points(
                "[4, 4]",
                "[(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0), (20, 0, 0), (21, 0, 0), (21, 1, 0), (20, 1, 0)]",
            )
        ),
        STATS,
        "is not inside the outer loop",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "container_two_points.usda",
        scene(container=container_points("[2]", "[(0, 0, 0), (10, 0, 0)]")),
        VALIDATE,
        "distinct points",
        prim="/Scene/Container",
        attribute="points",
    )
    add(
        "container_cubic.usda",
        scene(container=CONTAINER_CURVES.replace('"linear"', '"cubic"')),
        VALIDATE,
        "curves must be linear",
        prim="/Scene/Container",
        attribute="type",
    )

    # Other schema mistakes.
    add(
        "xform_order_names_missing_op.usda",
        scene(element_attrs='        uniform token[] xformOpOrder = ["xformOp:translate"]\n'),
        VALIDATE,
        "names xformOp:translate, which is not authored",
        prim="/Scene/Square",
        attribute="xformOpOrder",
    )
    add(
        "unknown_api_schema.usda",
        scene(element_api='"ApakElmentAPI"'),
        VALIDATE,
        "unknown API schema",
        prim="/Scene/Square",
        attribute="apiSchemas",
    )
    add(
        "unknown_attribute.usda",
        scene(settings=SETTINGS + "    int apak:option:slice = 4\n"),
        VALIDATE,
        "unknown attribute",
        prim="/Scene",
        attribute="apak:option:slice",
    )
    add(
        "time_sampled_option.usda",
        scene(
            settings=SETTINGS.replace("int apak:option:slices = 4", "int apak:option:slices.timeSamples = {0: 4, 1: 8}")
        ),
        VALIDATE,
        "must not be time-sampled",
        prim="/Scene",
        attribute="apak:option:slices",
    )
    add(
        "bad_device.usda",
        scene(settings=SETTINGS + '    token apak:option:device = "tpu"\n'),
        PACK,
        "must be 'cpu', 'cuda' or 'cuda:N'",
        prim="/Scene",
        attribute="apak:option:device",
    )
    add(
        "zero_slices.usda",
        scene(settings=SETTINGS.replace("slices = 4", "slices = 0")),
        PACK,
        "must be >= 1",
        prim="/Scene",
        attribute="apak:option:slices",
    )
    return c


def _crate_bytes(text: str) -> bytes:
    """The .usdc encoding of a .usda text."""
    import tempfile

    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(HERE))))
    from pxr import Sdf

    import apak_scene  # noqa: F401  (registers the schema)

    with tempfile.TemporaryDirectory() as tmp:
        layer = Sdf.Layer.CreateAnonymous(".usda")
        layer.ImportFromString(text)
        path = os.path.join(tmp, "scene.usdc")
        layer.Export(path)
        with open(path, "rb") as f:
            return f.read()


# --------------------------------------------------------------------------- SVG

SVG_OPEN = '<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">\n'
TRIANGLE = '  <path id="body" d="M10 10 L90 10 L90 90 Z" fill="#c04020"/>\n'


def svg_cases():
    c = {}

    add = case_adder(c, "svg/")

    add(
        "broken_path_data.svg",
        SVG_OPEN + '  <path id="fin" d="M10 10 L90 x 90 90 Z"/>\n</svg>\n',
        SVG_ELEMENT,
        "bad path data at offset 11: expected a number",
        prim="fin",
        attribute="d",
    )
    add(
        "path_without_moveto.svg",
        SVG_OPEN + '  <path id="fin" d="10 10 L90 10 L90 90 Z"/>\n</svg>\n',
        SVG_ELEMENT,
        "must begin with a moveto",
        prim="fin",
        attribute="d",
    )
    add(
        "bad_arc_flag.svg",
        SVG_OPEN + '  <path id="fin" d="M10 10 A 5 5 0 2 1 20 20 Z"/>\n</svg>\n',
        SVG_CONTAINER,
        "expected an arc flag",
        prim="fin",
        attribute="d",
    )
    add(
        "only_unknown_elements.svg",
        SVG_OPEN + '  <fish length="3"/>\n  <bubble><pop/></bubble>\n'
        '  <text x="10" y="10">not a shape</text>\n</svg>\n',
        SVG_ELEMENT,
        "no filled shapes found",
    )
    add(
        "no_closed_shapes.svg",
        SVG_OPEN + '  <line x1="0" y1="0" x2="90" y2="90" stroke="black"/>\n'
        '  <path d="M0 0 L50 50" fill="red"/>\n  <polyline points="0 0 10 10 20 20"/>\n'
        '  <rect width="50" height="50" fill="none" stroke="black"/>\n</svg>\n',
        SVG_ELEMENT,
        "the filled shapes have zero area",
    )
    add(
        "enormous_coordinates.svg",
        SVG_OPEN + '  <path id="far" d="M0 0 L1e30 0 L1e30 1e30 Z"/>\n</svg>\n',
        SVG_ELEMENT,
        "coordinates beyond 1e+09",
        prim="far",
        attribute="d",
    )
    add(
        "overflowing_transform.svg",
        SVG_OPEN + '  <g transform="scale(1e300)"><g transform="scale(1e300)">\n'
        '    <rect id="box" width="1" height="1"/>\n  </g></g>\n</svg>\n',
        SVG_CONTAINER,
        "non-finite coordinates",
        prim="box",
    )
    add(
        "extreme_arc_radii.svg",
        SVG_OPEN + '  <path d="M10 10 a 1e-300 1e300 0 1 1 1 1 a 1e-300 1e300 0 1 1 1 1 Z"/>\n</svg>\n',
        SVG_ELEMENT,
        "the filled shapes have zero area",
    )
    add(
        "external_entity.svg",
        '<?xml version="1.0"?>\n<!DOCTYPE svg [\n'
        '  <!ENTITY secret SYSTEM "file:///etc/hostname">\n]>\n'
        + SVG_OPEN
        + "  <text>&secret;</text>\n"
        + TRIANGLE
        + "</svg>\n",
        SVG_ELEMENT,
        "declares the external XML entity 'secret'",
    )
    add(
        "external_parameter_entity.svg",
        '<?xml version="1.0"?>\n<!DOCTYPE svg [\n'
        '  <!ENTITY % remote SYSTEM "file:///etc/hostname">\n  %remote;\n]>\n' + SVG_OPEN + TRIANGLE + "</svg>\n",
        SVG_CONTAINER,
        "external XML entity 'remote'",
    )
    lol = ['  <!ENTITY lol0 "lol">']
    for i in range(1, 10):
        lol.append(f'  <!ENTITY lol{i} "' + f"&lol{i - 1};" * 10 + '">')
    add(
        "entity_bomb.svg",
        '<?xml version="1.0"?>\n<!DOCTYPE svg [\n'
        + "\n".join(lol)
        + "\n]>\n"
        + SVG_OPEN
        + "  <text>&lol9;</text>\n"
        + TRIANGLE
        + "</svg>\n",
        SVG_ELEMENT,
        "entity expansion is not allowed",
    )
    groups = ['  <defs>\n    <path id="u0" d="M10 10 L90 10 L90 90 Z"/>']
    for i in range(1, 9):
        groups.append(f'    <g id="u{i}">' + f'<use href="#u{i - 1}"/>' * 10 + "</g>")
    add(
        "use_bomb.svg",
        SVG_OPEN + "\n".join(groups) + '\n  </defs>\n  <use href="#u8"/>\n</svg>\n',
        SVG_ELEMENT,
        "shapes once <use> references are expanded",
    )
    add(
        "use_cycle.svg",
        SVG_OPEN + '  <g id="loop">\n    <use href="#loop"/>\n' + TRIANGLE + "  </g>\n</svg>\n",
        SVG_ELEMENT,
        "circular",
        attribute="href",
    )
    add(
        "deep_nesting.svg",
        SVG_OPEN + "<g>" * 400 + TRIANGLE + "</g>" * 400 + "\n</svg>\n",
        SVG_ELEMENT,
        "nested more than 150 deep",
    )
    add(
        "not_xml.svg",
        b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR definitely not XML",
        SVG_ELEMENT,
        "not a well-formed XML file",
    )
    add("empty.svg", b"", SVG_CONTAINER, "not a well-formed XML file")
    add("not_svg.svg", "<html><body><p>hello</p></body></html>\n", SVG_ELEMENT, "not an SVG file")
    add(
        "container_disjoint.svg",
        SVG_OPEN + '  <rect width="10" height="10"/>\n  <rect x="50" y="50" width="10" height="10"/>\n</svg>\n',
        SVG_CONTAINER,
        "2 disjoint regions",
    )
    add(
        "bad_transform.svg",
        SVG_OPEN + '  <path id="fin" transform="rotate(x)" d="M10 10 L90 10 L90 90 Z"/>\n</svg>\n',
        SVG_ELEMENT,
        "bad transform",
        prim="fin",
        attribute="transform",
    )
    add(
        "zero_viewbox.svg",
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 0 0">\n' + TRIANGLE + "</svg>\n",
        SVG_ELEMENT,
        "viewBox width and height must be positive",
        attribute="viewBox",
    )
    return c


# --------------------------------------------------------------------------- PNG masks


def png(width, height, rows, color_type=0, bit_depth=8, cut=None) -> bytes:
    """A minimal PNG (no filter, one IDAT), optionally cut short."""

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    raw = b"".join(b"\x00" + r for r in rows)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    return data[:cut] if cut else data


def mask_cases():
    c = {}

    def add(name, content, expect):
        c["mask/" + name] = (content, {"command": SVG_CONTAINER, "expect": expect})

    add("empty.png", png(16, 16, [bytes(16)] * 16), "the mask is empty")
    add("full.png", png(16, 16, [b"\xff" * 16] * 16), "the mask is full")
    add("not_an_image.png", b"A text file that calls itself a PNG.\n", "not a readable image")
    add("zero_bytes.png", b"", "not a readable image")
    add("truncated.png", png(16, 16, [bytes(16)] * 16)[:45], "cannot read the mask image's pixels")
    add(
        "tiny_region.png",
        png(16, 16, [bytes(16)] * 7 + [bytes(7) + b"\xff\xff" + bytes(7)] * 2 + [bytes(16)] * 7),
        "largest region is too small",
    )
    add("header_claims_huge.png", png(100000, 100000, [bytes(8)]), "not a readable image")
    w = 9000  # 81 Mpx, 1 bit per pixel: a few KiB of file, GiB once traced
    add("too_many_pixels.png", png(w, w, [bytes((w + 7) // 8)] * w, bit_depth=1), "the limit is 64 Mpx")
    return c


# --------------------------------------------------------------------------- good inputs


def good_files():
    square = (
        '<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">\n'
        '  <rect width="100" height="100"/>\n</svg>\n'
    )
    library = (
        """#usda 1.0
(
    defaultPrim = "Library"
)

def Scope "Library"
{
    def Xform "Square" (
        prepend apiSchemas = ["ApakElementAPI"]
    )
    {
        def BasisCurves "body"
        {
"""
        + ELEMENT_BODY
        + """        }
    }
}
"""
    )
    nested = scene(element_meta="        prepend references = @../library.usda@</Library/Square>\n", artwork=False)
    ring = [bytes(3) + b"\xff" * 10 + bytes(3)] * 3
    return {
        "good/element.svg": SVG_OPEN + TRIANGLE + "</svg>\n",
        "good/container.svg": square,
        "good/mask.png": png(16, 16, [bytes(16)] * 3 + ring * 3 + [bytes(16)] * 4),
        "good/scene.usda": scene(),
        "good/library.usda": library,
        # A scene that references a file outside its own folder.
        "good/nested/scene_referencing_parent_folder.usda": nested,
    }


def main() -> None:
    rnd = random.Random(20240608)
    cases = {**usd_cases(rnd), **svg_cases(), **mask_cases()}
    manifest = {}
    for rel, (content, entry) in sorted(cases.items()):
        _write(rel, content)
        manifest[rel] = entry
    for rel, content in good_files().items():
        _write(rel, content)
    with open(os.path.join(HERE, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1, sort_keys=True)
        f.write("\n")
    print(f"{len(manifest)} bad inputs written under {HERE}")


def _write(rel: str, content) -> None:
    path = os.path.join(HERE, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(content.encode() if isinstance(content, str) else content)


if __name__ == "__main__":
    main()
