"""AnimationPak for Blender 4.2+: pack animated 2D elements into a container from inside Blender.

The scene's settings (`scene.apak`) name a container object and collections of element and guide
objects; `bpy.ops.apak.pack()` writes them as an apak scene file (usda_text: text only, since
Blender's USD and usd-core must not share a process), runs the `apak` command line in a subprocess
and imports the packed stage with Blender's own USD importer into the "AnimationPak" collection.
"""

from __future__ import annotations

import bpy

from . import operators, pack_job, panel, properties

_CLASSES = (
    properties.ApakSceneSettings,
    properties.ApakPreferences,
    operators.APAK_OT_pack,
    operators.APAK_OT_resume,
    operators.APAK_OT_cancel,
    panel.VIEW3D_PT_animationpak,
)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.apak = bpy.props.PointerProperty(type=properties.ApakSceneSettings)


def unregister():
    job = pack_job.active_job()
    if job is not None:
        job.cancel()  # apak writes its checkpoint; nothing is left running when the add-on goes
    del bpy.types.Scene.apak
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
