"""Target points: each guided instance's anchor vertex on every slice, and where its guide wants it;
and which elements are guided."""

from __future__ import annotations

import numpy as np

from apak_scene.scene import Options
from solver.model_build.layout import instances, slice_first_vertices, slice_rest_times
from solver.types import Layout


def target_arrays(layout: Layout, options: Options) -> dict[str, np.ndarray]:
    anchors, points, guided = [], [], []
    for element, (p, vertex_base, _) in enumerate(instances(layout)):
        if p.guide is not None:
            guided.append(element)
            anchors.append(slice_first_vertices(p, vertex_base) + p.anchor)
            points.append(np.concatenate([p.targets, slice_rest_times(p, options)[:, None]], axis=1))
    vertex_target = -np.ones(layout.vertex_count, dtype=np.int32)
    target_points = np.zeros((0, 3))
    if anchors:
        anchor_vertices = np.concatenate(anchors)
        vertex_target[anchor_vertices] = np.arange(len(anchor_vertices), dtype=np.int32)
        target_points = np.concatenate(points)
    return {
        "vertex_target": vertex_target,
        "target_points": target_points.reshape(-1, 3),
        "guided_elements": np.asarray(guided, dtype=np.int32),
        "element_guided": np.isin(np.arange(len(layout.placed)), guided).astype(np.int32),
    }
