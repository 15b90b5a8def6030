"""The packed stage: a finished packing written to USD as time samples (`write`), read back and
validated (`read`); `layout` holds its prim paths, `values` the conversions both share.

Layout (the packed-stage contract of DESIGN.md, plus the `Paths` prims):

    /Packing                                 Xform, default prim; provenance in customData
    /Packing/Container                       BasisCurves, linear, periodic: outer outline, then holes; static
    /Packing/Elements/<name>                 Xform; customData elementName, sourcePrim, guided
    /Packing/Elements/<name>/Outline         BasisCurves, linear, periodic: silhouette, then holes; points per frame
    /Packing/Elements/<name>/Fill            Mesh of triangles, fixed topology, per-face displayColor; points per frame
    /Packing/Elements/<name>/Paths/<path>    BasisCurves per vector path (paint order), constant displayColor,
                                             points per frame; purpose "guide" (data for our own redraw)
    /Packing/Spacetime                       Xform; customData timeScale
    /Packing/Spacetime/<name>                Mesh of the envelope in (x, y, t * timeScale), static, purpose "guide";
                                             its points are the slices, slice after slice, verticesPerSlice
                                             each, the first boundaryCount of a slice its outer boundary in
                                             order; customData sliceTriangles (int[], 3 per triangle, into
                                             one slice's vertices) is the slice triangulation, absent in
                                             stages written before it was kept

Time codes run 0 … frames-1, one per frame, with framesPerSecond = timeCodesPerSecond = the
playback rate, so a DCC app plays one frame per time code.

The artwork is flat, in the xy plane at z = 0, in the scene's own units. The stage says
upAxis = "Z": xy is then the ground plane, and the top view of a Z-up app (Blender, and Houdini
or usdview told to use Z-up) shows the artwork as authored, x to the right and y up, never
mirrored; Blender imports it without an axis conversion. The spacetime guide meshes stack time
up the z axis, the usual picture of a spacetime envelope. Y-up apps that ignore upAxis show the
same artwork, face on, in their front view.

Curves carry a constant width of 1/500 of the container's larger side, because renderers
otherwise draw unwidthed curves one scene unit wide, which is a hairline or a blob depending
on the scene's units.
"""

import apak_scene  # noqa: F401  (registers the schema before pxr is used)
from exporters.usd_stage.layout import CONTAINER, ELEMENTS, ROOT, SPACETIME, UP_AXIS, USD_EXTENSIONS
from exporters.usd_stage.read import read_packed_stage, read_spacetime, validate_stage, validate_stage_report
from exporters.usd_stage.values import unique_identifiers, usd_dict
from exporters.usd_stage.write import write_packed_stage

__all__ = ["CONTAINER", "ELEMENTS", "ROOT", "SPACETIME", "UP_AXIS", "USD_EXTENSIONS", "read_packed_stage",
           "read_spacetime", "unique_identifiers", "usd_dict", "validate_stage", "validate_stage_report",
           "write_packed_stage"]
