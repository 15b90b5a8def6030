"""bpy.ops.apak.pack, .resume and .cancel.

Interactively Pack and Resume are modal: a window timer calls the job's tick (pack_job) and shows
its progress in the status bar and the panel, and Esc cancels. In background mode, without a
window, or with wait=True they block until the pack ends. Every error is one report line.
"""

# No `from __future__ import annotations`: Blender reads property annotations as live objects, not strings.

import bpy
from bpy.props import BoolProperty

from . import pack_job

TIMER_S = 0.25


def _redraw_sidebars(context: bpy.types.Context) -> None:
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


class _PackOperator:
    wait: BoolProperty(
        name="Wait", default=False, options={"SKIP_SAVE"}, description="Block until the pack ends (no progress shown)"
    )
    resume = False

    @classmethod
    def poll(cls, context):
        return pack_job.active_job() is None and context.scene is not None

    def execute(self, context):
        try:
            self._job = pack_job.start_pack(context, resume=self.resume)
        except pack_job.PackError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if self.wait or bpy.app.background or context.window is None:
            return self._ended(self._job.wait(context))
        self._timer = context.window_manager.event_timer_add(TIMER_S, window=context.window)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def invoke(self, context, _event):
        return self.execute(context)

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._job.cancel()  # the next ticks see apak write its checkpoint and exit
            return {"RUNNING_MODAL"}  # this Esc was for the pack, not for whatever is under the mouse
        if event.type == "TIMER":
            outcome = self._job.tick(context)
            context.workspace.status_text_set(None if outcome else self._job.status_line())
            _redraw_sidebars(context)
            if outcome is not None:
                context.window_manager.event_timer_remove(self._timer)
                return self._ended(outcome)
        return {"PASS_THROUGH"}

    def _ended(self, outcome: pack_job.Outcome):
        kind = {"FINISHED": "INFO", "CANCELLED": "WARNING"}.get(outcome.state, "ERROR")
        self.report({kind}, outcome.message)
        return {"FINISHED"} if outcome.state == "FINISHED" else {"CANCELLED"}


class APAK_OT_pack(_PackOperator, bpy.types.Operator):
    bl_idname = "apak.pack"
    bl_label = "Pack"
    bl_description = "Write the scene for apak, pack it in a subprocess and import the packed stage"


class APAK_OT_resume(_PackOperator, bpy.types.Operator):
    bl_idname = "apak.resume"
    bl_label = "Resume"
    bl_description = "Continue the cancelled pack from its checkpoint"
    resume = True

    @classmethod
    def poll(cls, context):
        return super().poll(context) and bool(context.scene.apak.checkpoint_path)


class APAK_OT_cancel(bpy.types.Operator):
    bl_idname = "apak.cancel"
    bl_label = "Cancel"
    bl_description = "Stop the running pack; it leaves a checkpoint that Resume continues from"

    @classmethod
    def poll(cls, _context):
        return pack_job.active_job() is not None

    def execute(self, _context):
        pack_job.active_job().cancel()
        return {"FINISHED"}
