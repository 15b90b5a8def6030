"""Pack the small test scene and say what its packed stage holds, for tests/dcc/test_blender_import.py.

Run by the main venv's Python (`python tests/dcc/pack_stage.py OUT.usda`), never inside Blender: it
uses the project and usd-core's pxr, which must not share a process with bpy's own USD. Prints one
JSON object: the stage's time range and rate, the camera, and per element its Fill's prim path, bound
material, linear colour, its time samples and its points at every frame, all read back from the
written file with pxr."""

from __future__ import annotations

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # tests/, for scenes

from pxr import Usd, UsdGeom, UsdShade  # noqa: E402
from scenes import small_scene  # noqa: E402

from apak.pipeline import quiet_warp, run  # noqa: E402


def describe(path: str) -> dict:
    stage = Usd.Stage.Open(path)
    camera = UsdGeom.Camera(stage.GetPrimAtPath("/Packing/Camera"))
    elements = []
    for prim in stage.GetPrimAtPath("/Packing/Elements").GetChildren():
        fill = prim.GetChild("Fill")
        material, _ = UsdShade.MaterialBindingAPI(fill).ComputeBoundMaterial()
        shader = UsdShade.Shader(material.GetPrim().GetChild("PreviewSurface"))
        points = UsdGeom.Mesh(fill).GetPointsAttr()
        elements.append(
            {
                "name": prim.GetName(),
                "fill": str(fill.GetPath()),
                "material": material.GetPrim().GetName(),
                "color": list(shader.GetInput("diffuseColor").Get()),
                "pointSamples": points.GetTimeSamples(),
                # Every frame's points, between samples as USD interpolates them (the writer keys only
                # where that would move a point by more than its tolerance): what Blender shows there.
                "points": {
                    str(code): [list(p) for p in points.Get(code)]
                    for code in range(int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode()) + 1)
                },
            }
        )
    return {
        "stage": os.path.abspath(path),
        "startTimeCode": stage.GetStartTimeCode(),
        "endTimeCode": stage.GetEndTimeCode(),
        "framesPerSecond": stage.GetFramesPerSecond(),
        "upAxis": UsdGeom.GetStageUpAxis(stage),
        "camera": {
            "projection": camera.GetProjectionAttr().Get(),
            "horizontalAperture": camera.GetHorizontalApertureAttr().Get(),
            "verticalAperture": camera.GetVerticalApertureAttr().Get(),
        },
        "elements": elements,
    }


if __name__ == "__main__":
    out = sys.argv[1]
    quiet_warp()
    scene = small_scene(count=3, slices=6, frames=12, max_iterations=80)
    if run(scene, out).stage is None:
        sys.exit("the pack was interrupted")
    print(json.dumps(describe(out)))
