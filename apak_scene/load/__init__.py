"""Load and validate an AnimationPak USD stage into a plain `Scene`.

`load(path)` opens the stage, checks it and returns a `Scene` (see scene.py); any problem
raises `SceneError` naming the file, the prim path and the attribute, in one line.
`summarize(scene)` is the text `apak validate` prints.

The stage layout convention is documented beside its reader, one module per prim kind:
options (ApakSceneAPI), container (ApakContainerAPI), element (ApakElementAPI), guide
(ApakGuideAPI); geometry and attributes hold the checks they share, stage the opening and
the time range, scene_reader the pass over the stage.
"""

from __future__ import annotations

from ..polygon import signed_area
from .attributes import MAX_COORDINATE
from .container import ORIENTATION_FIELDS
from .element import ELEMENT_ORIENTATIONS
from .options import (
    BOUNDARY_SAMPLINGS,
    MAX_ELEMENTS,
    MAX_FRAMES,
    MAX_SLICES,
    MAX_TIME_PROBES,
    MEMORY_LIMIT,
    MIRRORS,
    check_options,
    frames_of_time_range,
    option_attributes,
)
from .scene_reader import load, load_stage
from .schema import (
    CONTAINER_API,
    ELEMENT_API,
    GUIDE_API,
    SCENE_API,
    SCHEMAS,
    camel_to_snake,
    schema_definition,
    snake_to_camel,
)
from .stage import open_stage
from .summary import summarize

__all__ = [
    "CONTAINER_API",
    "ELEMENT_API",
    "ELEMENT_ORIENTATIONS",
    "GUIDE_API",
    "MAX_COORDINATE",
    "BOUNDARY_SAMPLINGS",
    "MAX_ELEMENTS",
    "MAX_FRAMES",
    "MAX_SLICES",
    "MAX_TIME_PROBES",
    "MEMORY_LIMIT",
    "MIRRORS",
    "ORIENTATION_FIELDS",
    "SCENE_API",
    "SCHEMAS",
    "camel_to_snake",
    "check_options",
    "frames_of_time_range",
    "load",
    "load_stage",
    "open_stage",
    "option_attributes",
    "schema_definition",
    "signed_area",
    "snake_to_camel",
    "summarize",
]
