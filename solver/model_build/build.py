"""Scene -> Model + State: each topic's host arrays, uploaded once."""

from __future__ import annotations

from apak_scene.scene import Scene
from solver.model_build.container import container_arrays
from solver.model_build.field import field_arrays
from solver.model_build.layout import layout_scene, time_extent
from solver.model_build.loops import loop_arrays
from solver.model_build.probes import probe_arrays
from solver.model_build.slices import slice_arrays, slice_orientation_arrays
from solver.model_build.springs import spring_arrays
from solver.model_build.targets import target_arrays
from solver.model_build.triangles import envelope_arrays, slice_triangle_arrays
from solver.model_build.upload import initial_state, upload
from solver.model_build.vertices import vertex_arrays
from solver.types import Layout, Model, State


def build_model(
    scene: Scene, device: str = "cpu", seed: int | None = None, layout: Layout | None = None
) -> tuple[Model, State, Layout]:
    """The Model and initial State of a scene; `layout` (default: `layout_scene`'s) fixes the instances."""
    if layout is None:
        layout = layout_scene(scene, seed)
    options = scene.options
    host = {
        "options": options,
        "time_extent": time_extent(options),
        **vertex_arrays(layout, options),
        **slice_arrays(scene, layout),
        **slice_orientation_arrays(scene, layout),
        **spring_arrays(layout),
        **slice_triangle_arrays(layout),
        **envelope_arrays(layout),
        **target_arrays(layout, options),
        **loop_arrays(layout),
        **probe_arrays(layout, options),
        **container_arrays(scene, layout.frame),
        **field_arrays(scene, layout.frame),
    }
    model = upload(host, device)
    return model, initial_state(model), layout
