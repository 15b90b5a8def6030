"""Author the icon scene's options and element colours on a stage written by `apak import-svg`.

    .venv/bin/python examples/icons/set_options.py examples/icons/icon_heart.usda

`apak import-svg` writes every option at its default and keeps the icons' SVG fill (black, as
Material Design Icons ship). This sets the settings prim's content (10 slices of unanimated
elements, 30 frames, 30 seeded elements; every other option at its default) and gives each
element's paths one colour of a fixed palette, so neighbours can be told apart in renders.
"""

from __future__ import annotations

import sys

from pxr import Gf, Sdf, Usd, UsdGeom

import apak_scene  # noqa: F401  (registers the schema before any stage is opened)

OPTIONS = {
    "apak:option:slices": (Sdf.ValueTypeNames.Int, 10),
    "apak:option:frames": (Sdf.ValueTypeNames.Int, 30),
    "apak:option:elementCount": (Sdf.ValueTypeNames.Int, 30),
}

PALETTE = [  # linear RGB
    (0.80, 0.18, 0.12),
    (0.90, 0.55, 0.05),
    (0.62, 0.62, 0.02),
    (0.20, 0.55, 0.12),
    (0.04, 0.45, 0.40),
    (0.05, 0.30, 0.70),
    (0.30, 0.15, 0.65),
    (0.60, 0.10, 0.50),
    (0.35, 0.22, 0.10),
    (0.15, 0.15, 0.15),
    (0.85, 0.30, 0.45),
    (0.10, 0.60, 0.75),
    (0.45, 0.70, 0.10),
    (0.70, 0.40, 0.20),
]


def main(path: str) -> int:
    stage = Usd.Stage.Open(path)
    scene = stage.GetDefaultPrim()
    for name, (kind, value) in OPTIONS.items():
        attr = scene.GetAttribute(name)
        if not attr or not attr.IsAuthored():
            attr = scene.CreateAttribute(name, kind)
        attr.Set(value)
    library = scene.GetChild("Library")
    for i, element in enumerate(library.GetChildren()):
        color = Gf.Vec3f(*PALETTE[i % len(PALETTE)])
        for prim in Usd.PrimRange(element):
            if prim.IsA(UsdGeom.BasisCurves):
                UsdGeom.Gprim(prim).GetDisplayColorAttr().Set([color])
    stage.GetRootLayer().Save()
    print(f"{path}: options and colours set on {scene.GetPath()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
