"""What the user sets, per scene (`scene.apak`), and the add-on preference naming apak."""

# No `from __future__ import annotations`: Blender reads property annotations as live objects, not strings.

import bpy
from bpy.props import EnumProperty, FloatProperty, IntProperty, IntVectorProperty, PointerProperty, StringProperty


class ApakSceneSettings(bpy.types.PropertyGroup):
    container: PointerProperty(
        name="Container",
        # No poll to filter the picker to curves and meshes: a Python poll callback crashes bpy 4.2
        # as a module when it exits (segmentation fault). capture.py checks the type at each pack.
        type=bpy.types.Object,
        description="A closed curve or flat mesh in the XY plane to pack into; its holes count, and "
        "if it is animated over the frame range, so is the container",
    )
    elements: PointerProperty(
        name="Elements",
        type=bpy.types.Collection,
        description="The element library: each curve or mesh one element, its outline over the frame "
        "range its keyframed art, its object animation its transform animation, its material's base "
        "colour its fill",
    )
    guides: PointerProperty(
        name="Guides",
        type=bpy.types.Collection,
        description="Optional guided elements: each object's own animated location gives its targets",
    )
    element_count: IntProperty(
        name="Count", default=20, min=1, max=10000, description="How many library elements to pack"
    )
    preset: EnumProperty(
        name="Preset",
        items=[
            ("DRAFT", "Draft", "A first look in seconds (apak pack --preset draft)"),
            ("FINAL", "Final", "The scene as authored (apak pack --preset final)"),
        ],
        default="FINAL",
    )
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the element placement")
    animation_frames: IntVectorProperty(
        name="Animation frames",
        size=2,
        default=(0, 0),
        description="The frames the objects' animation is read from, first to last (the last closes the "
        "loop); 0, 0: the scene's frame range. A pack sets it to the range it read, since importing the "
        "result sets the scene's range to the packed loop, one frame shorter",
    )
    result_path: StringProperty(
        name="Result", subtype="FILE_PATH", description="The last packed stage (set after a pack)"
    )
    result_elements: IntProperty(name="Elements packed")
    result_coverage: FloatProperty(name="Coverage", description="Mean share of the container covered")
    result_crossing: FloatProperty(name="Worst crossing", description="Largest crossing figure over the frames")
    result_seconds: FloatProperty(name="Time", unit="TIME_ABSOLUTE", description="The solver's wall time")
    progress_text: StringProperty(name="Progress")
    progress_fraction: FloatProperty(name="Progress", min=0.0, max=1.0)
    # The cancelled run Resume continues: its checkpoint, and the scene file and preset it ran with.
    checkpoint_path: StringProperty(subtype="FILE_PATH")
    checkpoint_scene_path: StringProperty(subtype="FILE_PATH")
    checkpoint_preset: StringProperty()


class ApakPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    apak_executable: StringProperty(
        name="apak executable",
        subtype="FILE_PATH",
        description="The apak command to run; empty: the APAK environment variable, else apak on PATH",
    )

    def draw(self, _context):
        self.layout.prop(self, "apak_executable")
        self.layout.label(text="Empty: the APAK environment variable, else apak on PATH")
