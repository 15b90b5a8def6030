"""Packing-quality metrics of a finished animation, frame by frame and summarised.

`check_frames` measures a list of `Frame`s; `check_packed_stage` reads a packed stage and
measures its frames (optionally with MuJoCo's contact reference beside the polygon overlaps).
The report is plain JSON: dicts, lists, str, int, float, bool and None (never NaN).

Geometry. An element's shape at a frame is the even-odd fill of its silhouette loops (outer
outline and holes) as a shapely polygon; the container is its outer loop minus its holes, at
the frame's time: an animated container (`exporters.container.AnimatedContainerShape`) is
measured per frame, and A is then that frame's container area wherever a figure is a share
of it. A = container area, L = the container's larger bounding-box side over every frame (the "container size"),
fps = the playback rate. A "summary" is {per_frame: [...], mean, min, max} over frames (or
{mean, min, max} over elements).

Top-level names of the report, with units:

frames, elements            counts
container_area              A at frame 0, scene units^2
container_areas             summary of A per frame (constant for a static container)
container_size              L, scene units
fps, loop, times            playback rate; whether the animation loops; frame times t in [0, 1]
coverage                    summary of area(union of shapes ∩ container) / A (fraction)
overlap                     summary of sum over pairs of area(S_i ∩ S_j) / A (fraction; pairs
                            below 1e-12 A are touching and left out), plus
                            worst_pair {frame, time, a, b, area (scene units^2), fraction (of A)} or None,
                            slices {frames: [...indices], mean, min, max} over the frames at slice times,
                            between {count, mean, min, max} over the other frames (None when there are none),
                            pairs_per_frame: [[{a, b, ia, ib, area}], ...] overlapping pairs of each frame
                            (ia < ib: element indices)
containment                 summary of sum over elements of area(S_i − container) / A (fraction), plus
                            worst_element {frame, time, name, area, fraction} or None
outside                     summary of max over elements of area(S_i − container) / area(S_i), the
                            largest share of an element's own area outside its frame's container
                            (fraction; 0 for an element without area), plus
                            worst {frame, time, name, area, share} (over all frames) or None
crossing                    summary of the largest area(S_i ∩ S_j) / min(area(S_i), area(S_j)) over the
                            overlapping pairs of `overlap` (fraction of the smaller element, at most 1;
                            0 for a frame without any): one element lying wholly on another gives 1, however
                            small it is beside the container. Plus worst {frame, time, a, b, fraction}
                            (the largest over all frames) or None, threshold 0.1, frames_over (how many
                            frames have crossing > threshold) and frames_over_list [their indices]
size_steadiness             per element, packed_ratio = max_k area(S_k) / min_k area(S_k) over the frames,
                            scripted_ratio = the same ratio of its scripted animation alone (provenance
                            scriptedArea; 1, a static script, without it), steadiness = packed_ratio /
                            scripted_ratio (dimensionless; 1 = as steady as the script, a pulsating
                            element judged against its own pulse; None when a shape has no area):
                            elements {name: {packed_ratio, scripted_ratio, steadiness, scripted_from
                            "provenance" | "static"}}, median and max of steadiness over elements, worst
                            (the element of the largest steadiness) or None, per_frame_area {name:
                            [area(S_k) per frame]} (scene units^2)
evenness                    negative-space points: the cell centres of a square grid of spacing
                            `evenness_spacing` * L that lie in the container and outside every
                            shape; d = their distances to the nearest shape (scene units).
                            mean: summary of the mean of d (scene units); cv: summary of
                            std(d) / mean(d) (dimensionless); mean_relative: summary of mean(d) / L;
                            spacing (scene units); points_per_frame: [counts]
temporal_coherence          per element (see `temporal_coherence`): acceleration, the mean
                            |c_{k+1} - 2 c_k + c_{k-1}| * fps^2 / L of the shape's area centroid c
                            (container sizes per s^2), and shape_change, the mean
                            |(q_{k+1} - mean q_{k+1}) - (q_k - mean q_k)| * fps / L over the fill
                            points q (container sizes per s: rotation and deformation, not
                            translation); elements {name: {acceleration, shape_change}},
                            acceleration and shape_change {mean, min, max} over elements
deformation                 per element, each fill-mesh edge's length ratio r = l / l_ref against a
                            reference, divided by the median ratio of the element at that frame (so
                            uniform growth or scaling is no deformation): mean and max of |r / median - 1|
                            (dimensionless). reference: "rest" when provenance has restFill, else
                            "first-frame". elements {name: {mean, max}}, mean and max {mean, min, max}
                            over elements, per_frame [mean over elements]
guides                      {} unless provenance has "guides" (see `guide_distances`); else
                            elements {name: {times, distances (scene units), relative (/ L), mean, max}},
                            mean and max over all targets (scene units), mean_relative, max_relative
loop_error                  {value, method, units, partners, partners_from}: see `loop_error`
                            (methods "exact", "estimate", "not-looping") and, for a packed
                            stage, `slice_loop_error` (method "slices");
                            partners {name: partner name} for the elements that loop onto
                            another (guides swapping places), partners_from "provenance",
                            "matched" or "none" (see `loop_partners`)
file, mujoco                `check_packed_stage` only: the stage's absolute path, and with
                            mujoco=True the MuJoCo section (see `mujoco_check`)

What the metrics read from info["provenance"] (all optional): "framesPerSecond", "loop";
"sliceTimes" [t, ...] or "options": {"slices": n_s} (the frames at slice times); "guides":
{name: {"targets": [[x, y, t], ...], "anchor": int | {"face", "bary"} | [face, b0, b1, b2],
"loopTo": partner name}}; "loopTo": {name: partner name}; "restFill": {name: (P, 2) or
(frames, P, 2) rest fill points}; "scriptedArea": {name: [scripted area at each frame]}. Nested
lists may be JSON text, as USD customData holds them.

`parse_bounds` and `broken_bounds` turn a report into pass or fail (`apak check --fail-on`).

Modules: `report` builds the report from `shapes` (the per-frame area figures), `sizes` (size
steadiness, deformation), `motion` (temporal coherence, guides), `loops` (loop partners and
error) and `crosscheck` (MuJoCo); `bounds` judges it; `values` holds the plain-JSON helpers.
"""

from apak_scene.polygon import even_odd_shape

from .bounds import BOUNDS, broken_bounds, parse_bounds
from .crosscheck import DEFAULT_MUJOCO_FRAMES, mujoco_check
from .loops import loop_error, loop_partners, slice_loop_error
from .motion import guide_distances, temporal_coherence
from .report import SLICE_TIME_TOLERANCE, check_frames, check_packed_stage, slice_frame_indices
from .shapes import CROSSING_THRESHOLD, DEFAULT_EVENNESS_SPACING, OVERLAP_AREA_FLOOR, container_polygon
from .sizes import deformation, size_steadiness

__all__ = [
    "BOUNDS",
    "CROSSING_THRESHOLD",
    "DEFAULT_EVENNESS_SPACING",
    "DEFAULT_MUJOCO_FRAMES",
    "OVERLAP_AREA_FLOOR",
    "SLICE_TIME_TOLERANCE",
    "broken_bounds",
    "check_frames",
    "check_packed_stage",
    "container_polygon",
    "deformation",
    "even_odd_shape",  # re-exported: the shape every metric measures, from apak_scene.polygon
    "guide_distances",
    "loop_error",
    "loop_partners",
    "mujoco_check",
    "parse_bounds",
    "size_steadiness",
    "slice_frame_indices",
    "slice_loop_error",
    "temporal_coherence",
]
