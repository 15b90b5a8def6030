"""The Packing of a finished (or interrupted) run, read off the device State."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from apak_scene.scene import Scene
from solver.model_build.layout import simulated_container
from solver.result.packing import PackedElement, Packing
from solver.types import Layout, Model, State


def _camel(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(w.capitalize() for w in rest)


def packing_from_state(scene: Scene, model: Model, layout: Layout, state: State, **run) -> Packing:
    positions = state.positions.numpy().astype(np.float64)
    scales = state.slice_scale.numpy().astype(np.float64)
    elements = []
    for e, p in enumerate(layout.placed):
        st = p.spacetime
        n_s, nv = st.slices, st.vertices_per_slice
        base = int(layout.vertex_base[e])
        xyt = positions[base : base + n_s * nv].reshape(n_s, nv, 3)
        mesh = st.mesh
        elements.append(
            PackedElement(
                name=p.name,
                source_prim=st.element.prim_path,
                guided=p.guide is not None,
                slice_times=xyt[:, 0, 2] / model.time_extent,
                slice_vertices=layout.frame.to_scene(xyt[:, :, :2]),
                triangles=mesh.triangles.astype(np.int64),
                boundary=np.arange(mesh.boundary_count, dtype=np.int64),
                paths=mesh.paths,
                silhouette=mesh.silhouette,
                fill=mesh.fill,
                envelope_faces=st.envelope_faces,
                rest_slice_vertices=layout.frame.to_scene(p.positions),
                secondary=p.secondary,
                slice_scales=scales[int(layout.slice_base[e]) : int(layout.slice_base[e]) + n_s],
            )
        )
    o = scene.options
    guides = {p.name: {"targets": p.guide.targets.tolist()} for p in layout.placed if p.guide is not None}
    partners = {p.name: layout.placed[p.loop_partner].name for p in layout.placed if p.loop_partner >= 0}
    return Packing(
        scene_path=scene.path,
        container_outer=scene.container.outer,
        container_holes=list(scene.container.holes),
        container_keys=simulated_container(scene).keys,  # a static pack of an animated container sees t = 0
        elements=elements,
        loop=o.loop,
        frames=o.frames,
        frames_per_second=o.frames_per_second,
        seed=o.seed,
        device=model.device,
        options={_camel(k): v for k, v in asdict(o).items()},
        sizes=layout.sizes["total"],
        start_time_code=scene.start_time_code,
        end_time_code=scene.end_time_code,
        guides=guides,
        loop_partners=partners,
        meters_per_unit=scene.meters_per_unit,
        up_axis=scene.up_axis,
        time_codes_per_second=scene.time_codes_per_second,
        **run,
    )
