"""The packed stage's prim paths, axis, widths, colours and camera placement (docs/packed_stage.md)."""

from __future__ import annotations

from pxr import UsdGeom

ROOT = "/Packing"
CONTAINER = "/Packing/Container"
ELEMENTS = "/Packing/Elements"
SPACETIME = "/Packing/Spacetime"
CAMERA = "/Packing/Camera"
MATERIALS = "/Packing/Materials"
CONTAINER_MESH = "/Packing/ContainerMesh"

UP_AXIS = UsdGeom.Tokens.z
CURVE_WIDTH_FRACTION = 1.0 / 500.0
# .usdz: one zip package (the stage as .usdc inside), for Apple's tools and single-file viewers.
USD_EXTENSIONS = (".usda", ".usdc", ".usd", ".usdz")

CONTAINER_COLOR = (0.15, 0.15, 0.15)
OUTLINE_COLOR = (0.05, 0.05, 0.05)
FALLBACK_COLOR = (0.5, 0.5, 0.5)
# customData of a path prim that refers to its element's Outline for its points: int[], the Outline
# vertex at which each of its loops starts (absent where every loop starts where the Outline's does).
OUTLINE_START = "outlineStart"
CONTAINER_FILL_COLOR = (0.85, 0.85, 0.85)  # as the scenes draw their containers

# The camera: its margin round the container and its height above z = 0, the latter in multiples
# of the spacetime time scale (the guides' top); the container mesh sits this fraction of the
# container's larger side below z = 0.
CAMERA_MARGIN = 0.05
CAMERA_HEIGHT = 2.0
CONTAINER_MESH_DEPTH = 1e-3


# --------------------------------------------------------------------------------------------
# writing


def codes_per_loop(count: int, loop: bool) -> int:
    """Time codes per unit of loop time t in a stage of `count` frames: frame k sits at time code
    k and at the frame time of `solver.result.frames.frame_times`, k / count when looping (t = 1 is time
    code `count`, one past the last frame, since it is frame 0 again), k / (count - 1) otherwise."""
    return count if loop else max(count - 1, 1)
