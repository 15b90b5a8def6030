"""The systems the paper compares with, on the same scenes, so the metrics can show what the
spacetime method buys (paper Fig. 13, `paper-facts.md`):

- "static": every slice packed without time springs, so each frame is packed for itself
  (RepulsionPak-style); slices still see each other's envelopes, but nothing ties an element's
  frames together.
- "rigid": the spacetime packing with every slice kept a rigid (rotated, translated, grown) copy
  of its reference: elements may only translate and rotate, the limitation of spectral packing.
- "cavd": Animosaics-style: sites relaxed at t = 0 by Lloyd's algorithm on the container's
  Voronoi diagram (centroidal area Voronoi), each element sized to fit its cell, then carried
  along unchanged: the scripted animation plays in place and nothing is re-packed. In an
  animated container the sites are relaxed again at every slice in that slice's container, and
  each element, its size fixed, follows its site.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import shapely
import warp as wp
from scipy.spatial import Voronoi
from shapely.geometry import Polygon

from apak_scene.scene import Scene
from solver.kernels.forces import slice_xy_centroid
from solver.model_build import layout_scene
from solver.model_build.layout import simulated_container
from solver.model_build.placement import slice_container_polygons
from solver.result.packing import PackedElement, Packing
from solver.types import BOX, Model, State, StopReason

LLOYD_ITERATIONS = 40
LLOYD_ITERATIONS_PER_SLICE = 5  # further relaxation at each later slice of an animated container


def static_scene(scene: Scene) -> Scene:
    return replace(scene, options=replace(scene.options, k_time=0.0))


@wp.kernel
def rigid_slice_kernel(
    # Model:
    reference: wp.array(dtype=wp.vec3),
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_vertex_count: wp.array(dtype=wp.int32),
    slice_reference_centroid: wp.array(dtype=wp.vec2),
    # State in:
    slice_scale: wp.array(dtype=wp.float32),
    # Out: each slice's vertices, replaced in place
    positions: wp.array(dtype=wp.vec3),
):
    """Replace a slice by the rotated, translated copy of its grown reference that fits it best."""
    s = wp.tid()
    first = slice_first_vertex[s]
    n = slice_vertex_count[s]
    g = slice_scale[s]
    cr = slice_reference_centroid[s]
    centre = slice_xy_centroid(positions, first, n)
    sin_sum = float(0.0)
    cos_sum = float(0.0)
    for k in range(n):
        r = reference[first + k]
        x = positions[first + k]
        a = g * wp.vec2(r[0] - cr[0], r[1] - cr[1])
        b = wp.vec2(x[0] - centre[0], x[1] - centre[1])
        sin_sum += a[0] * b[1] - a[1] * b[0]
        cos_sum += a[0] * b[0] + a[1] * b[1]
    angle = wp.atan2(sin_sum, cos_sum)
    c = wp.cos(angle)
    sn = wp.sin(angle)
    for k in range(n):
        r = reference[first + k]
        a = g * wp.vec2(r[0] - cr[0], r[1] - cr[1])
        t = positions[first + k][2]
        positions[first + k] = wp.vec3(centre[0] + c * a[0] - sn * a[1], centre[1] + sn * a[0] + c * a[1], t)


def make_rigid(model: Model, state: State) -> None:
    wp.launch(
        rigid_slice_kernel,
        dim=model.slice_count,
        inputs=[
            model.reference,
            model.slice_first_vertex,
            model.slice_vertex_count,
            model.slice_reference_centroid,
            state.slice_scale,
        ],
        outputs=[state.positions],
        device=model.device,
    )


def _voronoi_cells(sites: np.ndarray, region: Polygon) -> list[Polygon]:
    """Voronoi cells of the sites clipped to the region (mirror points far away close every cell)."""
    minx, miny, maxx, maxy = region.bounds
    span = 10.0 * max(maxx - minx, maxy - miny)
    far = np.array(
        [[minx - span, miny - span], [maxx + span, miny - span], [maxx + span, maxy + span], [minx - span, maxy + span]]
    )
    vor = Voronoi(np.concatenate([sites, far]))
    cells = []
    for i in range(len(sites)):
        ring = vor.regions[vor.point_region[i]]
        cell = Polygon(vor.vertices[ring]).intersection(region) if -1 not in ring else region
        cells.append(cell if not cell.is_empty else region)
    return cells


def _fit_scale(shape: np.ndarray, site: np.ndarray, cell: Polygon, start: float) -> float:
    """The largest scale (bisection) at which the shape, centred on the site, lies inside its cell."""
    lo, hi = 0.0, start
    while shapely.within(Polygon(site + shape * hi), cell) and hi < 1e3 * start:
        lo, hi = hi, 2.0 * hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if shapely.within(Polygon(site + shape * mid), cell):
            lo = mid
        else:
            hi = mid
    return lo


def _relaxed_sites(sites: np.ndarray, region: Polygon, iterations: int) -> np.ndarray:
    """Lloyd's algorithm: each site moved to its Voronoi cell's centroid, `iterations` times."""
    for _ in range(iterations):
        sites = np.array([np.asarray(c.centroid.coords[0]) for c in _voronoi_cells(sites, region)])
    return sites


def _slice_sites(sites: np.ndarray, regions: list[Polygon], loop: bool) -> tuple[np.ndarray, list[list[Polygon]]]:
    """The relaxed sites and their cells at every slice: (n_s, n, 2) and n_s lists of n cells.
    Relaxed at the first slice; an animated container's later slices start from the slice
    before and relax a little more, so each site follows the container and its cell. In a loop
    the sites' drift over it is spread back along t, so the last slice's sites are the first's."""
    per_slice = []
    for k, region in enumerate(regions):
        if k and region is regions[k - 1]:
            per_slice.append(per_slice[-1])
            continue
        sites = _relaxed_sites(sites, region, LLOYD_ITERATIONS if not k else LLOYD_ITERATIONS_PER_SLICE)
        per_slice.append(sites)
    per_slice = np.stack(per_slice)
    if loop and len(regions) > 1 and regions[-1] is not regions[0]:
        share = np.linspace(0.0, 1.0, len(regions))[:, None, None]
        per_slice = per_slice + share * (per_slice[0] - per_slice[-1])
    cells, last = [], None
    for k, region in enumerate(regions):
        if not (k and region is regions[k - 1] and np.array_equal(per_slice[k], per_slice[k - 1])):
            last = _voronoi_cells(per_slice[k], region)
        cells.append(last)
    return per_slice, cells


def cavd_packing(scene: Scene) -> Packing:
    """Place, relax and size the elements at t = 0, then let them animate in place; in an animated
    container the sites are relaxed again in each slice's container and the elements follow them."""
    layout = layout_scene(scene)
    frame = layout.frame
    container = simulated_container(scene)  # a still pack of an animated container sees t = 0
    times = layout.placed[0].spacetime.slice_times if layout.placed else np.zeros(1)
    sites, cells = _slice_sites(
        np.array([p.positions[0].mean(axis=0) for p in layout.placed]),
        slice_container_polygons(container, frame, times),
        scene.options.loop,
    )
    elements = []
    for n, p in enumerate(layout.placed):
        st = p.spacetime
        nb = st.boundary_count
        centres = p.positions.mean(axis=1, keepdims=True)
        local = p.positions - centres  # every slice about its own centre
        offsets = centres - centres[0]  # a guided element's trajectory; zero for one animating in place
        # The site at every slice, (n_s, 1, 2); a guided element keeps its first, to follow its targets.
        site = sites[:, n][:, None, :] if p.guide is None else np.broadcast_to(sites[0, n], (len(sites), 1, 2))
        scale = _fit_scale(local[0, :nb], site[0], cells[0][n], 1.0)
        if p.guide is None:
            # Shrink further so that no slice of the animation leaves its cell.
            scale = min(
                [scale]
                + [_fit_scale(local[i, :nb], site[i] + offsets[i, 0], cells[i][n], scale) for i in range(st.slices)]
            )
        xy = site + offsets + local * scale
        mesh = st.mesh
        elements.append(
            PackedElement(
                name=p.name,
                source_prim=st.element.prim_path,
                guided=p.guide is not None,
                slice_times=st.slice_times.copy(),
                slice_vertices=frame.to_scene(xy),
                triangles=mesh.triangles.astype(np.int64),
                boundary=np.arange(nb, dtype=np.int64),
                paths=mesh.paths,
                silhouette=mesh.silhouette,
                fill=mesh.fill,
                envelope_faces=st.envelope_faces,
            )
        )
    o = scene.options
    return Packing(
        scene_path=scene.path,
        container_outer=scene.container.outer,
        container_holes=list(scene.container.holes),
        elements=elements,
        loop=o.loop,
        frames=o.frames,
        frames_per_second=o.frames_per_second,
        iterations=0,
        stop_reason=StopReason.BASELINE,
        wall_time_s=0.0,
        seed=o.seed,
        device="cpu",
        options={"method": "cavd", "box": BOX},
        sizes=layout.sizes["total"],
        start_time_code=scene.start_time_code,
        end_time_code=scene.end_time_code,
        meters_per_unit=scene.meters_per_unit,
        up_axis=scene.up_axis,
        time_codes_per_second=scene.time_codes_per_second,
        container_keys=container.keys,
    )


def _same_scene(scene: Scene) -> Scene:
    return scene


@dataclass(frozen=True)
class Method:
    """How one method packs: what it changes in the scene, what it projects each slice onto after
    the slice constraints, or (`direct`) a packing made without the simulation at all."""

    name: str
    prepare: Callable[[Scene], Scene] = _same_scene
    projection: Callable[[Model, State], None] | None = None
    direct: Callable[[Scene], Packing] | None = None


METHODS = {
    m.name: m
    for m in (
        Method("animationpak"),
        Method("static", prepare=static_scene),
        Method("rigid", projection=make_rigid),
        Method("cavd", direct=cavd_packing),
    )
}
