"""The AnimationPak scene description: the codeless USD schema, loading, validation, authoring, import.

Importing this package registers the codeless schema plugin in ``schema/`` with
USD's plugin registry, so that ``prim.ApplyAPI("ApakElementAPI")``, ``HasAPI`` and
the schema's fallback values work on every stage opened afterwards.
"""

from __future__ import annotations

import os as _os

from pxr import Plug as _Plug

SCHEMA_DIR = _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "schema")


def _register_schema() -> None:
    registry = _Plug.Registry()
    if registry.GetPluginWithName("apak") is None:
        registry.RegisterPlugins(SCHEMA_DIR)
    from pxr import Usd

    # USD builds its schema registry once, on first use; a plugin registered
    # after that is never seen, and every ApplyAPI would fail far from here.
    if Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("ApakSceneAPI") is None:
        raise ImportError(
            "apak_scene: the Apak USD schema could not be registered because USD's schema "
            "registry was already in use; import apak_scene before opening any USD stage"
        )


_register_schema()

from .author import SceneBuilder, write_scene  # noqa: E402
from .errors import SceneError  # noqa: E402
from .load import load, summarize  # noqa: E402
from .scene import (  # noqa: E402
    Container,
    Element,
    Guide,
    Options,
    PathKey,
    Scene,
    TransformKeys,
    VectorPath,
)

__all__ = [
    "SCHEMA_DIR",
    "Container",
    "Element",
    "Guide",
    "Options",
    "PathKey",
    "Scene",
    "SceneBuilder",
    "SceneError",
    "TransformKeys",
    "VectorPath",
    "load",
    "summarize",
    "write_scene",
]
