"""The packed stage: a finished packing written to USD as time samples (`write`, with `dcc` for
what DCC apps and renderers need beyond the data), read back and validated (`read`); `layout`
holds its prim paths, `values` the conversions both share.

The contract (prim paths and types, time codes, customData keys, units and axis, camera,
materials) is docs/packed_stage.md. In short:

    /Packing                                 Xform, default prim, kind assembly; provenance in customData
    /Packing/Container                       BasisCurves: outer outline, then holes; static, or points at the keys
                                             of an animated container (customData periodic)
    /Packing/ContainerMesh                   Mesh: the container's region, holes left out, just below z = 0; its
                                             points move with an animated container's
    /Packing/Camera                          Camera, orthographic, looking down -z at the container
    /Packing/Materials/Color_rrggbb          UsdPreviewSurface material per colour
    /Packing/Elements/<name>                 Xform, kind component; customData elementName, sourcePrim, guided
    /Packing/Elements/<name>/Outline         BasisCurves: silhouette, then holes; points at the element's keys
    /Packing/Elements/<name>/Fill            Mesh of triangles, per-face displayColor, bound material; points at keys
    /Packing/Elements/<name>/Paths/<path>    BasisCurves per vector path, purpose "guide"; points at keys, or,
                                             for a path that is the silhouette, an internal reference to the
                                             Outline (customData outlineStart: where each loop starts on it)
    /Packing/Spacetime/<name>                Mesh of the envelope in (x, y, t * timeScale), purpose "guide"

Time codes run 0 … frames-1, one per frame, at timeCodesPerSecond = framesPerSecond; an element's
points are sampled at its slice times (fractional time codes) that `exporters.key_reduction` keeps
within the provenance's keyTolerance, and linear between them, as USD interpolates. The artwork
lies in the xy plane at z = 0 in the scene's own units (its metersPerUnit), and the stage says
upAxis = "Z", so a Z-up app's top view shows it as authored.
"""

import apak_scene  # noqa: F401  (registers the schema before pxr is used)
from exporters.usd_stage.layout import (
    CAMERA,
    CONTAINER,
    CONTAINER_MESH,
    ELEMENTS,
    MATERIALS,
    ROOT,
    SPACETIME,
    UP_AXIS,
    USD_EXTENSIONS,
)
from exporters.usd_stage.read import read_packed_stage, read_spacetime, validate_stage, validate_stage_report
from exporters.usd_stage.values import unique_identifiers, usd_dict
from exporters.usd_stage.write import write_packed_stage

__all__ = [
    "CAMERA",
    "CONTAINER",
    "CONTAINER_MESH",
    "ELEMENTS",
    "MATERIALS",
    "ROOT",
    "SPACETIME",
    "UP_AXIS",
    "USD_EXTENSIONS",
    "read_packed_stage",
    "read_spacetime",
    "unique_identifiers",
    "usd_dict",
    "validate_stage",
    "validate_stage_report",
    "write_packed_stage",
]
