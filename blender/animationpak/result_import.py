"""The packed stage into the "AnimationPak" collection, replacing the previous result.

Blender's own USD importer does the reading (each element's Fill a mesh animated by a
MeshSequenceCache modifier, its UsdPreviewSurface material a Principled BSDF; the scene's frame
range set to the stage's, the loop). It imports into a fresh collection first; only once that
worked is the previous result removed, with the data only it used, so a failed import leaves the
scene as it was.
"""

from __future__ import annotations

import bpy

COLLECTION = "AnimationPak"


class ImportFailed(Exception):
    """Blender's importer refused the packed stage."""


def _layer_collection(layer: bpy.types.LayerCollection, collection: bpy.types.Collection):
    if layer.collection == collection:
        return layer
    for child in layer.children:
        found = _layer_collection(child, collection)
        if found is not None:
            return found
    return None


def result_collection(scene: bpy.types.Scene) -> bpy.types.Collection | None:
    """The scene's current result, if it has one."""
    return next((c for c in scene.collection.children if c.name == COLLECTION), None)


def remove_collection(collection: bpy.types.Collection) -> None:
    """A result collection, its objects and the meshes, curves, cameras, materials and cache files
    that nothing else uses."""
    objects = list(collection.all_objects)
    data = {obj.data for obj in objects if obj.data is not None}
    # Materials and cache files are used by the objects' data and modifiers: free only once those have gone.
    materials = {slot.material for obj in objects for slot in obj.material_slots if slot.material is not None}
    caches = {m.cache_file for obj in objects for m in obj.modifiers if m.type == "MESH_SEQUENCE_CACHE"}
    bpy.data.batch_remove(objects)
    for blocks in (data, materials | caches):
        bpy.data.batch_remove([block for block in blocks if block is not None and block.users == 0])
    bpy.data.batch_remove([*collection.children_recursive, collection])


def import_result(context: bpy.types.Context, stage_path: str) -> bpy.types.Collection:
    scene, view_layer = context.scene, context.view_layer
    previous = result_collection(scene)
    fresh = bpy.data.collections.new(COLLECTION)  # "AnimationPak.001" while the previous one exists
    scene.collection.children.link(fresh)
    active = view_layer.active_layer_collection
    frame_range = scene.frame_start, scene.frame_end, scene.frame_current
    view_layer.active_layer_collection = _layer_collection(view_layer.layer_collection, fresh)
    failure = None
    try:
        finished = bpy.ops.wm.usd_import(
            filepath=stage_path,
            set_frame_range=True,
            import_materials=True,
            import_usd_preview=True,
            import_guide=False,
            create_world_material=False,  # the user's world stays as it is
        )
        if finished != {"FINISHED"}:
            failure = f"{stage_path}: Blender's USD importer did not finish ({', '.join(finished)})"
    except RuntimeError as exc:  # the importer's own error report
        failure = str(exc).strip().splitlines()[-1]
    finally:
        view_layer.active_layer_collection = active
    if failure is not None:
        remove_collection(fresh)
        scene.frame_start, scene.frame_end, scene.frame_current = frame_range
        raise ImportFailed(failure)
    if previous is not None:
        remove_collection(previous)
    fresh.name = COLLECTION
    # Imported beside the previous result, the materials took suffixes ("Color_4dcc66.001"): now free, drop them.
    for material in {slot.material for obj in fresh.all_objects for slot in obj.material_slots if slot.material}:
        base, dot, number = material.name.rpartition(".")
        if dot and number.isdigit() and base not in bpy.data.materials:
            material.name = base
    return fresh
