"""Building a packing's Model (solver.types) from a scene: placement (`layout_scene`), one builder
of host arrays per topic (vertices, slices, springs, triangles, targets, loops, probes, container,
field), and one upload to the simulation device (`upload`)."""

from solver.model_build.build import build_model
from solver.model_build.container import container_clearance
from solver.model_build.field import sampled_field
from solver.model_build.layout import build_spacetime_elements, is_static, layout_from_placed, layout_scene, time_extent
from solver.model_build.probes import MAX_PROBES_PER_EDGE, PROBE_SPACING, probes_per_edge, time_edge_probes
from solver.model_build.upload import initial_state, upload

__all__ = [
    "MAX_PROBES_PER_EDGE",
    "PROBE_SPACING",
    "build_model",
    "build_spacetime_elements",
    "container_clearance",
    "initial_state",
    "is_static",
    "layout_from_placed",
    "layout_scene",
    "probes_per_edge",
    "sampled_field",
    "time_edge_probes",
    "time_extent",
    "upload",
]
