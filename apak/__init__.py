"""AnimationPak's front: the public Python API, the `apak` command line, sweeps and progress.

    import apak
    packing = apak.pack("scene.usda", slices=16)
    apak.save(packing, "packed.usda")

The scene description is `apak_scene` (schema, load, authoring, import); the solver `solver`;
the writers and metrics `exporters`. This package is the only one that uses all three.
"""

from apak_scene import Options, Scene, SceneBuilder, SceneError, write_scene

from .api import check, load, pack, render, save, with_options

__all__ = [
    "Options",
    "Scene",
    "SceneBuilder",
    "SceneError",
    "check",
    "load",
    "pack",
    "render",
    "save",
    "with_options",
    "write_scene",
]
