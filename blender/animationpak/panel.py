"""The "AnimationPak" tab of the 3D viewport's sidebar."""

from __future__ import annotations

import bpy

from . import pack_job


class VIEW3D_PT_animationpak(bpy.types.Panel):
    bl_idname = "VIEW3D_PT_animationpak"
    bl_label = "AnimationPak"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "AnimationPak"

    def draw(self, context):
        settings = context.scene.apak
        layout = self.layout
        for name in ("container", "elements", "guides", "element_count", "preset", "seed", "animation_frames"):
            layout.prop(settings, name)
        row = layout.row(align=True)
        row.operator("apak.pack", icon="PLAY")
        row.operator("apak.cancel", icon="CANCEL")
        row.operator("apak.resume", icon="FILE_REFRESH")
        if pack_job.active_job() is not None:
            layout.progress(factor=settings.progress_fraction, type="BAR", text=settings.progress_text)
        if settings.result_path:
            box = layout.box()
            box.label(text=f"{settings.result_elements} elements in {settings.result_seconds:.1f} s")
            box.label(text=f"Coverage {settings.result_coverage:.3f}")
            box.label(text=f"Worst crossing {settings.result_crossing:.4f}")
            box.prop(settings, "result_path", text="")
