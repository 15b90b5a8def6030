"""The plain scene specification: what `apak_scene.load` returns and what the solver reads.

No USD objects live here. Every array is a numpy array in the scene's own units;
animation times are already mapped from stage time codes to t in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class PathKey:
    """One keyframe of a vector path: its closed loops at animation time t.

    Every key of a path has the same loops with the same point counts, so that
    points correspond one to one across keys.
    """

    t: float
    loops: list[np.ndarray]  # each (N, 2) float64, closed implicitly (last point != first)


@dataclass
class VectorPath:
    """One filled path of an element's artwork (a `BasisCurves` prim, one curve per subpath).

    Filled with the even-odd rule, so a subpath inside another is a hole.
    A static path has exactly one key.
    """

    name: str
    prim_path: str
    color: np.ndarray  # (3,) linear RGB in [0, 1]
    keys: list[PathKey]

    @property
    def rest_loops(self) -> list[np.ndarray]:
        return self.keys[0].loops


@dataclass
class TransformKeys:
    """Scripted transform animation of an element (its xformOp time samples).

    Each array is sorted by t; an empty array means no animation of that op.
    Values are linearly interpolated between keys and held beyond the ends.
    The transform applies about the element's rest centroid: scale, then rotate, then translate.
    """

    rotate: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (K, 2): t, degrees CCW
    scale: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3): t, sx, sy
    translate: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3): t, dx, dy (scene units)

    @property
    def is_static(self) -> bool:
        return len(self.rotate) <= 1 and len(self.scale) <= 1 and len(self.translate) <= 1


@dataclass
class Element:
    """An element: its artwork, animation and packing attributes (`ApakElementAPI`)."""

    name: str
    prim_path: str
    paths: list[VectorPath]
    transform: TransformKeys = field(default_factory=TransformKeys)
    offset: float = 0.02  # Δs, relative to the element's unit square
    weight: float = 1.0  # relative frequency when drawing library elements for seeds
    orientation: str = "random"  # "random" | "preferred" | "field" (the container's orientation field)
    preferred_angle: float = 0.0  # degrees CCW; with "field", added to the field's direction
    torsion: bool = False  # torsional forces keep slice orientations
    secondary: bool = False  # only for the secondary pass: fills tubes of negative space left by the main pack

    @property
    def is_animated(self) -> bool:
        return any(len(p.keys) > 1 for p in self.paths) or not self.transform.is_static


@dataclass
class Guide:
    """A guided element instance (`ApakGuideAPI`): an element whose anchor follows targets."""

    element: Element  # the guided instance's own element description
    targets: np.ndarray  # (n, 3): x, y in scene units, t in [0, 1]; t[0] == 0, t[-1] == 1, increasing
    scales: np.ndarray | None = None  # (n,) relative scale at each target, or None
    orientations: np.ndarray | None = None  # (n,) degrees CCW at each target, or None
    loop_to: str | None = None  # name of the guided element whose t=0 slice this one's t=1 slice meets

    @property
    def name(self) -> str:
        return self.element.name


@dataclass
class ContainerKeys:
    """An animated container: its outer loop and holes at key times, linear in between.

    Every key has the same point count per loop. The keys' times are loop times in [0, 1],
    increasing. A looping scene's container loops too: past the last key it runs on to the
    first key at its time + 1 (so no key sits at t = 1). A scene that does not loop holds the
    first key before it and the last key after it, as USD holds time samples.
    """

    times: np.ndarray  # (K,) float64, K >= 2
    outer: np.ndarray  # (K, N, 2) scene units, counter-clockwise at every key
    holes: list[np.ndarray] = field(default_factory=list)  # each (K, M, 2), clockwise at every key
    periodic: bool = True

    def weights(self, t: float) -> tuple[int, int, float]:
        """The two keys that bound loop time t and the blend toward the second: (k0, k1, w)."""
        times, count = self.times, len(self.times)
        if self.periodic:
            t = float(t) % 1.0
            k1 = int(np.searchsorted(times, t, side="right"))
            k0 = (k1 - 1) % count
            k1 %= count
            t0 = times[k0] - (1.0 if t < times[k0] else 0.0)
            span = (times[k1] - t0) % 1.0 or 1.0
            return k0, k1, float((t - t0) / span)
        if t <= times[0]:
            return 0, 0, 0.0
        if t >= times[-1]:
            return count - 1, count - 1, 0.0
        k1 = int(np.searchsorted(times, t, side="right"))
        return k1 - 1, k1, float((t - times[k1 - 1]) / (times[k1] - times[k1 - 1]))

    def loops(self, k: int) -> list[np.ndarray]:
        """Key k's loops: the outer loop, then the holes."""
        return [self.outer[k], *(hole[k] for hole in self.holes)]

    def usd_samples(self, hold_ends: bool) -> list[tuple[float, list[np.ndarray]]]:
        """(t, [outer, *holes]) to author as USD time samples, so that USD's linear interpolation
        between samples, and its hold before the first and after the last, give `at(t)` at every t:
        every key, plus the shape at t = 0 where the first key is later and at t = 1 where the last
        is earlier. A periodic animation always gets them (its t = 1 is its start again, which a
        viewer then loops); one that is not gets them only with `hold_ends` (USD holds them anyway)."""
        samples = [(float(t), self.loops(k)) for k, t in enumerate(self.times)]
        if self.periodic or hold_ends:
            if self.times[0] > 0.0:
                outer, holes = self.at(0.0)
                samples.insert(0, (0.0, [outer, *holes]))
            if self.times[-1] < 1.0:
                outer, holes = self.at(1.0)
                samples.append((1.0, [outer, *holes]))
        return samples

    def at(self, t: float) -> tuple[np.ndarray, list[np.ndarray]]:
        """The outer loop and holes at loop time t."""
        k0, k1, w = self.weights(t)

        def blend(loops: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray((1.0 - w) * loops[k0] + w * loops[k1])

        return blend(self.outer), [blend(h) for h in self.holes]


@dataclass
class Container:
    """The container (`ApakContainerAPI`): an outer loop and holes, scene units.

    `outer` and `holes` are its shape at t = 0. An animated container also has `keys`, its
    shape over the loop; `at(t)` gives the shape at any time either way.
    """

    prim_path: str
    outer: np.ndarray  # (N, 2), counter-clockwise
    holes: list[np.ndarray] = field(default_factory=list)  # each (M, 2), clockwise
    mask_asset: str | None = None  # raster mask the outline was traced from, if any
    orientation_field: str = "none"  # "none" | "radial" | "tangential" | "grid"
    # With "grid": (rows, cols, 2) direction vectors sampled on a regular grid over the outer loop's
    # bounding box, row 0 at the bottom (min y), column 0 at the left (min x); bilinear in between.
    orientation_grid: np.ndarray | None = None
    keys: ContainerKeys | None = None  # None: static

    @property
    def animated(self) -> bool:
        return self.keys is not None

    def at(self, t: float) -> tuple[np.ndarray, list[np.ndarray]]:
        """The outer loop and holes at loop time t (the static shape when not animated)."""
        if self.keys is None:
            return self.outer, list(self.holes)
        return self.keys.at(t)


# Options.coarse_slices: pick the coarse stage from the slice count (Options.coarse_stage_slices).
AUTO_COARSE = -1
AUTO_COARSE_SLICES = 6
# ... from this many slices on; fewer pack directly (a coarse stage would save little).
AUTO_COARSE_MIN_SLICES = 20
# Where a slice's boundary vertices go (apak:option:boundarySampling; solver.elements.slice_mesh).
BOUNDARY_SAMPLINGS = ("even", "fitted")


@dataclass
class Options:
    """`apak:option:*` and `apak:force:*`: the authors' defaults, but for the route that packs every
    scene fast and full (README, "Defaults": growth rate, coarse stage and its refine length, fitted
    slices with outline probes, the drift limit, the boundary force; `apak pack --preset paper` gives
    the paper's own values).

    Lengths, time steps and force constants are in the authors' simulation box:
    the container's larger side spans 500 units and t runs from 0 to 500
    (see the README); `stop_distance` and `cell_size` too.
    """

    # apak:option:*
    slices: int = 100
    frames: int = 500
    frames_per_second: float = 30.0
    timestep: float = 0.05
    velocity_cap: float = 10.0
    initial_scale: float = 0.07  # element size relative to the container at the start
    max_scale: float = 15.0  # growth stops at this multiple of the initial scale
    growth_rate: float = 0.1  # growth per iteration, times the time step, in multiples of the initial scale
    growth_threshold: float = 3.0  # a slice grows only while its closest gap exceeds this
    stop_distance: float = 3.0  # stop when the largest per-slice closest gap falls below this
    max_iterations: int = 30000
    coarse_slices: int = (
        -1
    )  # > 0: pack with this many of the slices first, then refine; 0: off; -1: automatic (coarse_stage_slices)
    refine_iterations: int = 100  # iterations at full resolution after a coarse stage before the stop test
    refine_until_stalled: bool = False  # True: the full stage after a coarse stage runs to a stop criterion
    stall_window: int = 200  # > 0: stop a stage when mean g grew by less than stall_growth over this many iterations
    stall_growth: float = 0.0005  # relative growth of mean g over one stall window below which growth has stalled
    time_probes: int = (
        1  # collision probes on every time edge between two slices (0: slice vertices only, as the paper)
    )
    outline_probes: int = 2  # collision probes on every edge of a slice's outline (0: its vertices only, as the paper)
    secondary_elements: int = (
        0  # after the main pack, fill this many tubes of negative space; -1: every tube found; 0: off
    )
    max_slice_drift: float = (
        10.0  # > 0: neighbouring slices' offsets from their scripted path differ by at most this (box units)
    )
    growth_spread: float = 0.05  # a slice grows only while its g is within this fraction above its element's smallest g
    seed: int = 0
    loop: bool = True
    element_count: int = 0  # unguided elements to seed; 0 = fill by density
    density: float = 0.0  # unguided elements per unit container area (scene units), used when element_count == 0
    cell_size: float = 20.0
    mirror: str = "none"  # "none" | "x" (reflect across the vertical line through the container's centre) | "y"
    boundary_samples: int = 14  # boundary vertices per slice (the minimum, with auto_boundary_samples)
    auto_boundary_samples: bool = True  # spiky art whose samples would cut into it gets more (up to 56)
    boundary_sampling: str = "fitted"  # "even" (the paper's) | "fitted" (chords fitted to the art on the Δs outline)
    interior_spacing: float = 0.2  # interior sample spacing, relative to the element's unit square
    device: str = "cpu"
    # apak:force:*
    k_repulsion: float = 10.0
    repulsion_softness: float = 1.0
    k_edge: float = 20.0
    k_edge_end: float = 5.0  # edge stiffness eases linearly from k_edge to this at max scale; shear by the same ratio
    k_shear: float = 20.0
    k_negative_space: float = 0.1
    k_time: float = 0.002
    k_target: float = 0.1
    k_overlap: float = 5.0
    k_penetration: float = 5.0  # a point inside another element's envelope is pushed toward its nearest surface point
    k_boundary: float = 40.0
    k_torsion: float = 0.2
    k_time_torsion: float = 1.0  # a slice turns toward its neighbours in time (steady sizes between slices)
    k_temporal: float = 1.0

    def coarse_stage_slices(self) -> int:
        """Slices of the coarse stage as far as the options alone tell, 0 for none.

        coarse_slices as set, or for AUTO_COARSE (the default) AUTO_COARSE_SLICES where the scene has
        AUTO_COARSE_MIN_SLICES or more. For AUTO_COARSE the solver takes more where the script moves
        fast (solver.run.coarse_to_fine.auto_coarse_slices); this is the least it takes."""
        if self.coarse_slices != AUTO_COARSE:
            return self.coarse_slices if 2 <= self.coarse_slices < self.slices else 0
        return AUTO_COARSE_SLICES if self.slices >= AUTO_COARSE_MIN_SLICES else 0


@dataclass
class Scene:
    """Everything a packing needs, with no USD objects in it."""

    path: str  # the file it was loaded from ("" when built in memory)
    container: Container
    library: list[Element]  # unguided elements, drawn by weight for seed points
    guides: list[Guide]
    options: Options
    settings_prim: str = "/Scene"
    start_time_code: float = 0.0
    end_time_code: float = 1.0
    # The stage's own metadata, as USD reports it (its fallbacks where the stage authors none: 0.01,
    # "Y", 24); `authored_metadata` names those the stage does author. An in-memory scene has the
    # project's own: centimetres, Z up (the artwork lies in the xy ground plane), and no rate of its
    # own, so that writing it gives the stage its frames per second.
    meters_per_unit: float = 0.01
    up_axis: str = "Z"
    time_codes_per_second: float = 24.0
    authored_metadata: frozenset[str] = frozenset()  # of "metersPerUnit", "upAxis", "timeCodesPerSecond"
