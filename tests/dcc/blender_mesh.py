"""What Blender shows of an imported mesh, shared by the tests of tests/dcc (imported after bpy is)."""

import bpy
import numpy as np


def vertices_at(scene, obj, frame: int) -> np.ndarray:
    """The object's evaluated vertices at `frame` (modifiers applied: a MeshSequenceCache reads the stage)."""
    scene.frame_set(frame)
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = evaluated.to_mesh()
    try:
        return np.array([v.co[:] for v in mesh.vertices])
    finally:
        evaluated.to_mesh_clear()
