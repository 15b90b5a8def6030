"""The Apak schema as the loader sees it: the API names and what each one defines.

The schema is codeless (apak_scene/schema/); USD's schema registry is the one source of
the property names, types and fallback values read here.
"""

from __future__ import annotations

import re

from pxr import Usd

from ..errors import SceneError

SCENE_API = "ApakSceneAPI"
CONTAINER_API = "ApakContainerAPI"
ELEMENT_API = "ApakElementAPI"
GUIDE_API = "ApakGuideAPI"
SCHEMAS = (SCENE_API, CONTAINER_API, ELEMENT_API, GUIDE_API)


def camel_to_snake(name: str) -> str:
    """`velocityCap` -> `velocity_cap`, `kNegativeSpace` -> `k_negative_space`."""
    return re.sub(r"(?<!^)([A-Z])", r"_\1", name).lower()


def snake_to_camel(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(w[:1].upper() + w[1:] for w in rest)


def schema_definition(schema: str) -> Usd.PrimDefinition:
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(schema)
    if d is None:  # only when the plugin failed to register; apak_scene's import prevents it
        raise SceneError(f"the {schema} schema is not registered; import apak_scene first")
    return d


def schema_properties() -> dict[str, str]:
    """Every apak: property name -> the schema that defines it."""
    out = {}
    for s in SCHEMAS:
        for n in schema_definition(s).GetPropertyNames():
            out[n] = s
    return out
