"""Lottie import: an element's artwork and animation, or a container, from a Lottie file.

`read_lottie(path)` turns every fill of the animation into one `VectorPath` (closed polygon
loops, keyframed where they move) and the transforms all of them share into the element's
transform keys; `read_lottie_container(path)` takes one fill's shapes as the container, animated
or not. `read_lottie(path, flatten=True)` instead bakes what rlottie renders into one outline per
frame, for files whose features cannot be mapped.

The stages, one module each:

* `document`: the file (JSON or a dotLottie archive) parsed and checked against the Lottie schema;
* `walk`: the layers and groups walked to their fills, the shapes each paints and their transforms;
* `properties`: animatable properties and keyframe easing, evaluated at many frames at once;
* `geometry`: rectangles, ellipses, polystars and paths as cubic Béziers, flattened to polylines;
* `sample`: the sample times over the loop, and keyframes chosen from the samples;
* `read`: the entry points and the output frame;
* `baked`: the --flatten mode, rlottie's frames traced to outlines.
"""

from __future__ import annotations

from .document import MAX_FRAMES, read_document
from .read import FLATTEN_TOLERANCE, element_name, read_lottie, read_lottie_container
from .sample import KEY_TOLERANCE

__all__ = [
    "FLATTEN_TOLERANCE",
    "KEY_TOLERANCE",
    "MAX_FRAMES",
    "element_name",
    "read_document",
    "read_lottie",
    "read_lottie_container",
]
