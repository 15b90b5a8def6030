"""The solver's own overlap test applied to one frame, to set beside MuJoCo's (and the polygons').

The solver decides overlap in spacetime: a vertex is inside another element when the outward
normal of the nearest triangle of that element's envelope points away from it
(`solver.kernels.collision.collision_search`). Here the same test runs on a frame. Each element's outer
silhouette (the Outline's first loop, made counter-clockwise) is extruded into a closed prism
slab, side walls plus triangulated caps, between z = -h and z = +h with h the element's larger
bounding-box side: a point of the frame (z = 0) inside the element is nearer to a wall than
to a cap, so the distance the test finds is the 2D distance to the element's outline. Every
silhouette vertex (outer loop and holes) of every element is then tested against every other
element's slab with `closest_point_in_frame` from `solver.kernels.collision` and the solver's
tie-break at shared edges, in a Warp kernel, in the solver's 500-unit box. An element pair
overlaps when some vertex of one is inside the other; its depth is the largest such
vertex's distance to the other's outline, in scene units.

Like the solver, this test sees holes as filled (a slab is the outer outline) and finds an
overlap only through vertices: two shapes that cross without either having a vertex inside
the other (a plus sign of two sparse rectangles) are missed.

`compare_overlaps` runs this, MuJoCo (`solver.analysis.mujoco_reference`) and, as ground truth,
polygon intersection (shapely, even-odd fill of the silhouette loops) on one frame.
"""

from __future__ import annotations

import time

import numpy as np
import shapely
import triangle as tr
import warp as wp

from apak_scene.polygon import even_odd_shape
from solver.analysis.mujoco_reference import DEFAULT_TOLERANCE, length_scale, mujoco_overlaps
from solver.kernels.collision import closest_point_in_frame
from solver.result.frames import ContainerShape, Frame
from solver.types import BOX, NO_NEIGHBOUR, TIE_TOLERANCE


@wp.kernel
def frame_inside_kernel(
    # State in: the frame's points and element slabs
    points: wp.array(dtype=wp.vec3),
    point_element: wp.array(dtype=wp.int32),
    tri_a: wp.array(dtype=wp.vec3),
    tri_b: wp.array(dtype=wp.vec3),
    tri_c: wp.array(dtype=wp.vec3),
    element_first_face: wp.array(dtype=wp.int32),
    element_lo: wp.array(dtype=wp.vec2),
    element_hi: wp.array(dtype=wp.vec2),
    # Out:
    depth: wp.array2d(dtype=wp.float32),
):
    """depth[i, e]: the distance from point i to element e's slab when i is inside it, else -1.

    The nearest-triangle rule and its tie-break are those of `solver.kernels.collision.collision_search`; a point
    outside the element's bounding box cannot be inside and is skipped.
    """
    i, e = wp.tid()
    depth[i, e] = -1.0
    if point_element[i] == e:
        return
    p = points[i]
    lo = element_lo[e]
    hi = element_hi[e]
    if p[0] < lo[0] or p[1] < lo[1] or p[0] > hi[0] or p[1] > hi[1]:
        return
    nearest = float(NO_NEIGHBOUR)
    nearest_side = float(0.0)
    for f in range(element_first_face[e], element_first_face[e + 1]):
        a = tri_a[f]
        ab = tri_b[f] - a
        ac = tri_c[f] - a
        q = closest_point_in_frame(p, a, ab, ac, wp.vec3(wp.dot(ab, ab), wp.dot(ab, ac), wp.dot(ac, ac)))
        u = p - q
        d = wp.length(u)
        n = wp.normalize(wp.cross(ab, ac))
        side = wp.dot(u, n)
        if d < nearest - TIE_TOLERANCE or (d < nearest + TIE_TOLERANCE and wp.abs(side) > wp.abs(nearest_side)):
            nearest = wp.min(d, nearest)
            nearest_side = side
    if nearest < NO_NEIGHBOUR and nearest_side < 0.0:
        depth[i, e] = nearest


def _clean_loop(loop: np.ndarray) -> np.ndarray:
    """The loop without repeated consecutive points (nor a closing copy of the first), counter-clockwise."""
    pts = np.asarray(loop, dtype=np.float64).reshape(-1, 2)
    if len(pts) > 1:
        keep = np.any(pts != np.roll(pts, 1, axis=0), axis=1)
        pts = pts[keep]
    if len(pts) >= 3:
        x, y = pts[:, 0], pts[:, 1]
        if np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) < 0.0:
            pts = pts[::-1]
    return pts


def slab_triangles(loop: np.ndarray, half_height: float) -> np.ndarray:
    """The closed prism envelope of a counter-clockwise loop between z = -h and +h: (T, 3, 3),
    every triangle wound so that its normal points out of the prism."""
    pts = _clean_loop(loop)
    n = len(pts)
    if n < 3:
        return np.zeros((0, 3, 3))
    h = float(half_height)
    bottom = np.column_stack([pts, np.full(n, -h)])
    top = np.column_stack([pts, np.full(n, h)])
    nxt = np.roll(np.arange(n), -1)
    # Wall quad of edge i -> i+1: (a_i, a_j, b_j) and (a_i, b_j, b_i) face outward for a CCW loop.
    walls = np.concatenate(
        [
            np.stack([bottom, bottom[nxt], top[nxt]], axis=1),
            np.stack([bottom, top[nxt], top], axis=1),
        ]
    )
    segments = np.column_stack([np.arange(n), nxt])
    try:
        cdt = tr.triangulate({"vertices": pts, "segments": segments}, "pQ")
        cap_pts, cap_tris = np.asarray(cdt["vertices"], dtype=np.float64), np.asarray(cdt["triangles"], dtype=np.int64)
    except Exception:  # a degenerate loop: a fan still closes the slab
        cap_pts, cap_tris = pts, np.column_stack([np.zeros(n - 2, np.int64), np.arange(1, n - 1), np.arange(2, n)])
    a, b, c = cap_pts[cap_tris[:, 0]], cap_pts[cap_tris[:, 1]], cap_pts[cap_tris[:, 2]]
    ccw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) > 0.0
    cap_tris = np.where(ccw[:, None], cap_tris, cap_tris[:, ::-1])
    m = len(cap_pts)
    cap_top = np.column_stack([cap_pts, np.full(m, h)])[cap_tris]
    cap_bottom = np.column_stack([cap_pts, np.full(m, -h)])[cap_tris[:, ::-1]]
    return np.concatenate([walls, cap_top, cap_bottom])


def _frame_box(frame: Frame, container: ContainerShape | None):
    """Origin and factor that take scene units into the solver's box (larger side BOX)."""
    scale = length_scale(frame, container)
    if container is not None and len(container.outer):
        origin = np.asarray(container.outer, dtype=np.float64).reshape(-1, 2).min(axis=0)
    else:
        parts = [np.asarray(e.fill_points, dtype=np.float64).reshape(-1, 2) for e in frame.elements]
        parts += [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for e in frame.elements for lp in e.silhouette]
        parts = [p for p in parts if len(p)]
        origin = np.concatenate(parts).min(axis=0) if parts else np.zeros(2)
    return origin, BOX / scale, scale


def solver_overlaps(
    frame: Frame,
    *,
    container: ContainerShape | None = None,
    device: str | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> dict:
    """Overlapping element pairs of `frame` by the solver's inside test (see the module doc).

    Returns a JSON-friendly dict:
      pairs: [{a, b, ia, ib, depth, vertices}], deepest first; depth in scene units, the largest
             distance from a vertex of one element inside the other to the other's outline;
             vertices the number of inside vertices (both ways)
      max_depth, points (vertices tested), slab_triangles, tolerance (scene units),
      device, timing_ms: {build (slabs and arrays), detect (upload, kernel, read back)}
    """
    t0 = time.perf_counter()
    origin, to_box, scale = _frame_box(frame, container)
    faces, first, lows, highs, points, owner = [], [0], [], [], [], []
    for k, element in enumerate(frame.elements):
        loops = [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in element.silhouette]
        loops = [lp for lp in loops if len(lp)]
        outer = (loops[0] - origin) * to_box if loops else np.zeros((0, 2))
        if len(outer) >= 3:
            lo, hi = outer.min(axis=0), outer.max(axis=0)
            slab = slab_triangles(outer, float(np.max(hi - lo)) or 1.0)
        else:
            lo, hi, slab = np.zeros(2), -np.ones(2), np.zeros((0, 3, 3))
        faces.append(slab)
        first.append(first[-1] + len(slab))
        lows.append(lo)
        highs.append(hi)
        for lp in loops:
            points.append((lp - origin) * to_box)
            owner.append(np.full(len(lp), k, dtype=np.int32))
    tris = np.concatenate(faces) if first[-1] else np.zeros((0, 3, 3))
    pts = np.concatenate(points) if points else np.zeros((0, 2))
    owner_arr = np.concatenate(owner) if owner else np.zeros(0, np.int32)
    pts3 = np.column_stack([pts, np.zeros(len(pts))]).astype(np.float32)
    n_el = len(frame.elements)
    dev = wp.get_device(device)
    t1 = time.perf_counter()

    depth = np.full((len(pts3), n_el), -1.0, dtype=np.float32)
    if len(pts3) and n_el and len(tris):
        out = wp.empty((len(pts3), n_el), dtype=wp.float32, device=dev)
        wp.launch(
            frame_inside_kernel,
            dim=(len(pts3), n_el),
            inputs=[
                wp.array(pts3, dtype=wp.vec3, device=dev),
                wp.array(owner_arr.astype(np.int32), dtype=wp.int32, device=dev),
                wp.array(tris[:, 0].astype(np.float32), dtype=wp.vec3, device=dev),
                wp.array(tris[:, 1].astype(np.float32), dtype=wp.vec3, device=dev),
                wp.array(tris[:, 2].astype(np.float32), dtype=wp.vec3, device=dev),
                wp.array(np.asarray(first, dtype=np.int32), dtype=wp.int32, device=dev),
                wp.array(np.asarray(lows, dtype=np.float32).reshape(-1, 2), dtype=wp.vec2, device=dev),
                wp.array(np.asarray(highs, dtype=np.float32).reshape(-1, 2), dtype=wp.vec2, device=dev),
            ],
            outputs=[out],
            device=dev,
        )
        depth = out.numpy()
    t2 = time.perf_counter()

    tol_box = float(tolerance) * BOX
    best: dict[tuple[int, int], float] = {}
    hits: dict[tuple[int, int], int] = {}
    rows, cols = np.nonzero(depth > tol_box)
    for i, e in zip(rows, cols):
        a, b = int(owner_arr[i]), int(e)
        key = (min(a, b), max(a, b))
        best[key] = max(best.get(key, 0.0), float(depth[i, e]) / to_box)
        hits[key] = hits.get(key, 0) + 1
    pairs = [
        {
            "a": frame.elements[i].name,
            "b": frame.elements[j].name,
            "ia": i,
            "ib": j,
            "depth": d,
            "vertices": hits[(i, j)],
        }
        for (i, j), d in best.items()
    ]
    pairs.sort(key=lambda p: (-p["depth"], p["ia"], p["ib"]))
    return {
        "pairs": pairs,
        "max_depth": float(pairs[0]["depth"]) if pairs else 0.0,
        "points": int(len(pts3)),
        "slab_triangles": int(len(tris)),
        "tolerance": float(tolerance) * scale,
        "device": str(dev),
        "timing_ms": {"build": 1e3 * (t1 - t0), "detect": 1e3 * (t2 - t1)},
    }


def polygon_overlaps(
    frame: Frame, *, container: ContainerShape | None = None, tolerance: float = DEFAULT_TOLERANCE
) -> dict:
    """Ground truth: pairs whose even-odd silhouette shapes intersect in more than (tolerance * L)^2.

    Returns {pairs: [{a, b, ia, ib, area}] (scene units^2, largest first), tolerance_area}.
    """
    scale = length_scale(frame, container)
    shapes = [even_odd_shape(e.silhouette) for e in frame.elements]
    tree = shapely.STRtree(shapes)
    left, right = tree.query(shapes, predicate="intersects")
    min_area = (float(tolerance) * scale) ** 2
    pairs = []
    for i, j in zip(left, right):
        if i >= j:
            continue
        area = float(shapely.area(shapely.intersection(shapes[i], shapes[j])))
        if area > min_area:
            pairs.append(
                {"a": frame.elements[i].name, "b": frame.elements[j].name, "ia": int(i), "ib": int(j), "area": area}
            )
    pairs.sort(key=lambda p: (-p["area"], p["ia"], p["ib"]))
    return {"pairs": pairs, "tolerance_area": min_area}


def _keyed(pairs: list[dict]) -> dict[tuple[int, int], dict]:
    return {(p["ia"], p["ib"]): p for p in pairs}


def agreement(found: set, truth: set) -> float:
    """|found ∩ truth| / |found ∪ truth|; 1 when both are empty."""
    union = found | truth
    return 1.0 if not union else len(found & truth) / len(union)


def compare_overlaps(
    frame: Frame,
    *,
    container: ContainerShape | None = None,
    device: str | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    truth: bool = True,
    warm: bool = True,
) -> dict:
    """The solver's overlap test beside MuJoCo's on one frame (and polygon truth, with `truth`).

    Returns a JSON-friendly dict:
      both, only_solver, only_mujoco: [{a, b, ia, ib, solver_depth, mujoco_depth}] (depths in
        scene units; the missing one None)
      agreement: |both| / |solver ∪ mujoco| (1 when neither finds anything)
      largest_depth_difference: {a, b, ia, ib, solver_depth, mujoco_depth, difference} over the
        pairs both find, or None
      timing_ms: {solver (build + detect), solver_detect, mujoco (build + compile + collision),
        mujoco_collision}
      solver, mujoco: the two full results
      truth (with `truth`): polygon intersection as ground truth: {pairs (see
        `polygon_overlaps`), solver_agreement, mujoco_agreement (|found ∩ truth| / |found ∪ truth|),
        solver_missed, solver_extra, mujoco_missed, mujoco_extra ([[ia, ib], ...])}
    `warm` compiles and loads this module's kernels on the device before the timed run, so
    that the timing leaves out Warp's one-off compilation (a no-op once they are loaded).
    """
    if warm:
        wp.load_module(__name__, device=device)
    ours = solver_overlaps(frame, container=container, device=device, tolerance=tolerance)
    ref = mujoco_overlaps(frame, container=container, tolerance=tolerance)
    s, m = _keyed(ours["pairs"]), _keyed(ref["pairs"])

    def row(key):
        sp, mp = s.get(key), m.get(key)
        src = sp or mp
        return {
            "a": src["a"],
            "b": src["b"],
            "ia": key[0],
            "ib": key[1],
            "solver_depth": sp["depth"] if sp else None,
            "mujoco_depth": mp["depth"] if mp else None,
        }

    both = [row(k) for k in sorted(s.keys() & m.keys())]
    largest = None
    for r in both:
        diff = abs(r["solver_depth"] - r["mujoco_depth"])
        if largest is None or diff > largest["difference"]:
            largest = {**r, "difference": diff}
    t = ref["timing_ms"]
    out = {
        "both": both,
        "only_solver": [row(k) for k in sorted(s.keys() - m.keys())],
        "only_mujoco": [row(k) for k in sorted(m.keys() - s.keys())],
        "agreement": agreement(set(s), set(m)),
        "largest_depth_difference": largest,
        "timing_ms": {
            "solver": ours["timing_ms"]["build"] + ours["timing_ms"]["detect"],
            "solver_detect": ours["timing_ms"]["detect"],
            "mujoco": t["build"] + t["compile"] + t["kinematics"] + t["collision"],
            "mujoco_collision": t["collision"],
        },
        "solver": ours,
        "mujoco": ref,
    }
    if truth:
        poly = polygon_overlaps(frame, container=container, tolerance=tolerance)
        g = set(_keyed(poly["pairs"]))

        def listed(keys):
            return [list(k) for k in sorted(keys)]

        out["truth"] = {
            "pairs": poly["pairs"],
            "solver_agreement": agreement(set(s), g),
            "mujoco_agreement": agreement(set(m), g),
            "solver_missed": listed(g - set(s)),
            "solver_extra": listed(set(s) - g),
            "mujoco_missed": listed(g - set(m)),
            "mujoco_extra": listed(set(m) - g),
        }
    return out
