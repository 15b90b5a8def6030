"""MuJoCo as an independent contact reference: which elements of one frame overlap, and how deep.

A frame is 2D. To ask MuJoCo about it, every element becomes one free body whose geoms are
its Fill triangles, each extruded along z into a convex triangular prism that is much taller
than the container is wide (from z = -height to z = +height, height twice the container's
larger side by default). All prisms share that z range, so pushing two of them apart along z
costs 2 * height, more than any horizontal overlap: MuJoCo's penetration depth (-dist of a
contact) is then the horizontal minimum translation distance of the two triangles. A prism
thinner than the overlap would report its own thickness instead, which is why they are tall.

Facts that shape the model (measured with MuJoCo 4.0):

- MuJoCo generates no contacts between static or mocap bodies, so every body gets a free
  joint and its pose is set through qpos (body at the element's centroid, prisms relative
  to it).
- Geoms of one body never collide in MuJoCo, whatever their bitmasks; contype = conaffinity
  = 1 on every geom then makes every pair of different bodies collide. All bodies hang off
  the world body, which has no geoms, so parent filtering removes nothing.
- Gravity is zero; nothing is simulated. `mj_kinematics` places the geoms and
  `mj_collision` alone produces the contacts (the same ones `mj_forward` produces).
- Sliver triangles make qhull complain on stderr and add nothing measurable, so triangles
  whose smallest altitude is below `min_altitude` (relative to the length scale) are left out.

An element's depth against another is the largest penetration of any of its prism pairs:
for two overlapping convex pieces that is exact, for a pair of non-convex elements it is the
deepest overlap of one triangle against one triangle, a lower bound on the true minimum
translation distance of the two shapes.

The functions read `solver.result.frames.Frame`s: each element's `.name`, `.fill_points`, `.fill_faces`
and `.fill_colors`.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Sequence

import mujoco
import numpy as np

from apak_scene.atomic import write_text_atomic
from solver.result.frames import ContainerShape, Frame

DEFAULT_TOLERANCE = 1.0e-5  # depths at or below this fraction of the length scale count as touching
DEFAULT_MIN_ALTITUDE = 1.0e-5  # triangles thinner than this fraction of the length scale are left out


def length_scale(frame: Frame, container: ContainerShape | None = None) -> float:
    """The container's larger bounding-box side, or, without a container, that of all fill points."""
    if container is not None and len(container.outer):
        pts = np.asarray(container.outer, dtype=np.float64).reshape(-1, 2)
    else:
        parts = [np.asarray(e.fill_points, dtype=np.float64).reshape(-1, 2) for e in frame.elements]
        parts = [p for p in parts if len(p)]
        if not parts:
            return 1.0
        pts = np.concatenate(parts)
    side = float(np.max(pts.max(axis=0) - pts.min(axis=0)))
    return side if side > 0.0 and np.isfinite(side) else 1.0


def _element_triangles(frame: Frame, triangles) -> list[tuple[np.ndarray, np.ndarray]]:
    if triangles is not None:
        out = [
            (np.asarray(p, dtype=np.float64).reshape(-1, 2), np.asarray(f, dtype=np.int64).reshape(-1, 3))
            for p, f in triangles
        ]
        if len(out) != len(frame.elements):
            raise ValueError(f"{len(out)} triangle sets for {len(frame.elements)} elements")
        return out
    return [
        (
            np.asarray(e.fill_points, dtype=np.float64).reshape(-1, 2),
            np.asarray(e.fill_faces, dtype=np.int64).reshape(-1, 3),
        )
        for e in frame.elements
    ]


def _good_triangles(points: np.ndarray, faces: np.ndarray, min_altitude: float) -> np.ndarray:
    """Faces whose smallest altitude (2 * area / longest edge) reaches `min_altitude`."""
    if not len(faces):
        return faces
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    area2 = np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    longest = np.max(
        np.stack([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1)]), axis=0
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        altitude = np.where(longest > 0.0, area2 / longest, 0.0)
    keep = np.isfinite(altitude) & (altitude >= min_altitude)
    return faces[keep]


def _safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", str(text))


class ReferenceModel:
    """The MjSpec of one frame, and which element each body stands for."""

    def __init__(
        self,
        spec: mujoco.MjSpec,
        body_names: list[str],
        body_element: list[int],
        centroids: np.ndarray,
        scale: float,
        height: float,
        skipped: int,
        prisms: int,
    ):
        self.spec = spec
        self.body_names = body_names
        self.body_element = body_element  # body k (in creation order) is frame.elements[body_element[k]]
        self.centroids = centroids  # (bodies, 2) body positions
        self.scale = scale
        self.height = height
        self.skipped_triangles = skipped
        self.prisms = prisms


def build_spec(
    frame: Frame,
    triangles: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
    *,
    container: ContainerShape | None = None,
    height: float | None = None,
    min_altitude: float = DEFAULT_MIN_ALTITUDE,
    visual_container: bool = False,
) -> ReferenceModel:
    """The MuJoCo spec of `frame`: one free body per element, one prism mesh geom per triangle.

    `triangles` replaces the elements' Fill meshes: one (points (P, 2), faces (F, 3)) per
    element. `height` is the prisms' half-height (default: twice the length scale).
    `visual_container` adds the container outline as capsules that collide with nothing,
    for looking at the model in MuJoCo's viewer.
    """
    scale = length_scale(frame, container)
    half = 2.0 * scale if height is None else float(height)
    if not (np.isfinite(half) and half > 0.0):
        raise ValueError(f"the prism half-height must be positive, not {height}")
    sets = _element_triangles(frame, triangles)

    spec = mujoco.MjSpec()
    spec.modelname = "apak_frame"
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    names, owners, centres = [], [], []
    skipped = prisms = 0
    z = np.array([-half, -half, -half, half, half, half])
    for k, ((points, faces), element) in enumerate(zip(sets, frame.elements)):
        good = _good_triangles(points, faces, min_altitude * scale)
        skipped += len(faces) - len(good)
        if not len(good):
            continue  # nothing to collide: an element without a fill gets no body
        centre = points[np.unique(good)].mean(axis=0)
        name = f"e{k}_{_safe_name(element.name)}"
        body = spec.worldbody.add_body(name=name, pos=[float(centre[0]), float(centre[1]), 0.0])
        body.add_freejoint()
        colors = np.asarray(getattr(element, "fill_colors", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
        rgba = [*(colors.mean(axis=0) if len(colors) else (0.6, 0.6, 0.6)), 1.0]
        for j, face in enumerate(good):
            corners = points[face] - centre
            mesh = spec.add_mesh()
            mesh.name = f"{name}_t{j}"
            mesh.uservert = np.column_stack([np.concatenate([corners, corners]), z]).ravel().tolist()
            geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name)
            geom.contype = 1
            geom.conaffinity = 1
            geom.rgba = rgba
            prisms += 1
        names.append(name)
        owners.append(k)
        centres.append(centre)
    if visual_container and container is not None:
        radius = scale / 500.0
        for loop_index, loop in enumerate([container.outer, *container.holes]):
            loop = np.asarray(loop, dtype=np.float64).reshape(-1, 2)
            for i in range(len(loop)):
                a, b = loop[i], loop[(i + 1) % len(loop)]
                if np.allclose(a, b):
                    continue
                geom = spec.worldbody.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    size=[radius, 0.0, 0.0],
                    fromto=[a[0], a[1], 0.0, b[0], b[1], 0.0],
                )
                geom.name = f"container{loop_index}_{i}"
                geom.contype = 0
                geom.conaffinity = 0
                geom.rgba = [0.15, 0.15, 0.15, 1.0]
    return ReferenceModel(
        spec, names, owners, np.asarray(centres, dtype=np.float64).reshape(-1, 2), scale, half, skipped, prisms
    )


def mujoco_overlaps(
    frame: Frame,
    triangles: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
    *,
    container: ContainerShape | None = None,
    height: float | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    min_altitude: float = DEFAULT_MIN_ALTITUDE,
) -> dict:
    """The overlapping element pairs of `frame` according to MuJoCo's collision detection.

    Returns a JSON-friendly dict:
      pairs: [{a, b, ia, ib, depth, contacts}], deepest first; a, b element names, ia < ib
             their indices in frame.elements, depth in scene units (max over contacts of -dist),
             contacts the number of MuJoCo contacts between the two bodies
      max_depth (scene units, 0 when nothing overlaps), contacts (all of them), bodies, prisms,
      skipped_triangles, scale (the length scale), height (prism half-height),
      tolerance (scene units: depths at or below it are touching, not overlap),
      contact_overflow (True when MuJoCo ran out of contact memory: pairs may be missing),
      timing_ms: {build, compile, collision} (perf_counter; collision is mj_collision alone)
    """
    t0 = time.perf_counter()
    ref = build_spec(frame, triangles, container=container, height=height, min_altitude=min_altitude)
    t1 = time.perf_counter()
    model = ref.spec.compile()
    data = mujoco.MjData(model)
    t2 = time.perf_counter()
    body_ids = [model.body(name).id for name in ref.body_names]
    for body, centre in zip(body_ids, ref.centroids):
        adr = model.jnt_qposadr[model.body_jntadr[body]]
        data.qpos[adr : adr + 3] = (centre[0], centre[1], 0.0)
        data.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(model, data)
    t3 = time.perf_counter()
    mujoco.mj_collision(model, data)
    t4 = time.perf_counter()

    element_of_body = np.full(model.nbody, -1, dtype=np.int64)
    element_of_body[body_ids] = ref.body_element
    ncon = int(data.ncon)
    tol = float(tolerance) * ref.scale
    depth: dict[tuple[int, int], float] = {}
    count: dict[tuple[int, int], int] = {}
    if ncon:
        geoms = np.asarray(data.contact.geom[:ncon], dtype=np.int64).reshape(-1, 2)
        dists = np.asarray(data.contact.dist[:ncon], dtype=np.float64)
        owners = element_of_body[model.geom_bodyid[geoms]]
        for (ea, eb), dist in zip(owners, dists):
            if ea < 0 or eb < 0 or ea == eb:
                continue
            key = (int(min(ea, eb)), int(max(ea, eb)))
            depth[key] = max(depth.get(key, 0.0), float(-dist))
            count[key] = count.get(key, 0) + 1
    pairs = [
        {
            "a": frame.elements[i].name,
            "b": frame.elements[j].name,
            "ia": i,
            "ib": j,
            "depth": d,
            "contacts": count[(i, j)],
        }
        for (i, j), d in depth.items()
        if d > tol
    ]
    pairs.sort(key=lambda p: (-p["depth"], p["ia"], p["ib"]))
    return {
        "pairs": pairs,
        "max_depth": float(pairs[0]["depth"]) if pairs else 0.0,
        "contacts": ncon,
        "bodies": len(body_ids),
        "prisms": ref.prisms,
        "skipped_triangles": ref.skipped_triangles,
        "scale": ref.scale,
        "height": ref.height,
        "tolerance": tol,
        "contact_overflow": bool(data.warning[mujoco.mjtWarning.mjWARN_CONTACTFULL].number > 0),
        "timing_ms": {
            "build": 1e3 * (t1 - t0),
            "compile": 1e3 * (t2 - t1),
            "kinematics": 1e3 * (t3 - t2),
            "collision": 1e3 * (t4 - t3),
        },
    }


def export_mjcf(
    frame: Frame,
    path,
    triangles: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
    *,
    container: ContainerShape | None = None,
    height: float | None = None,
    min_altitude: float = DEFAULT_MIN_ALTITUDE,
) -> str:
    """Write the frame's reference model as MJCF at `path` (self-contained: meshes inline) and
    return the absolute path. With `container`, its outline is drawn as non-colliding capsules.
    The file appears whole or not at all (temporary file beside it, then renamed)."""
    target = os.path.abspath(os.fspath(path))
    folder, base = os.path.split(target)
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{target}: output folder {folder} does not exist")
    ref = build_spec(
        frame, triangles, container=container, height=height, min_altitude=min_altitude, visual_container=True
    )
    ref.spec.compile()  # fails here, not in the viewer, on a model MuJoCo cannot take
    xml = ref.spec.to_xml()
    write_text_atomic(target, xml)
    return target
