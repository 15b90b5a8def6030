"""The packed stage's prim paths, axis, widths and colours (the layout in the package docstring)."""

from __future__ import annotations

from pxr import UsdGeom

ROOT = "/Packing"
CONTAINER = "/Packing/Container"
ELEMENTS = "/Packing/Elements"
SPACETIME = "/Packing/Spacetime"

UP_AXIS = UsdGeom.Tokens.z
DEFAULT_METERS_PER_UNIT = 0.01  # USD's own fallback (centimetres), used when the scene names none
CURVE_WIDTH_FRACTION = 1.0 / 500.0
USD_EXTENSIONS = (".usda", ".usdc", ".usd")

CONTAINER_COLOR = (0.15, 0.15, 0.15)
OUTLINE_COLOR = (0.05, 0.05, 0.05)
FALLBACK_COLOR = (0.5, 0.5, 0.5)


# --------------------------------------------------------------------------------------------
# writing
