"""The entry points: an element, or a container, from a Lottie file.

Output frame: the composition's units with y flipped to point up (y_out = h - y), so the
artwork sits in [0, w] x [0, h] the right way up, as SVG import puts an SVG drawing.

Every fill becomes one `VectorPath` of the element, in paint order (the bottom one first),
its loops the shapes it paints flattened within `FLATTEN_TOLERANCE` of the element's size; its
colour the fill's at the first frame, made linear. The transforms that every painted shape
shares (a one-layer file's layer transform, a rig's root) become the element's transform keys
where they are a scale then a rotation (no shear between them): rotate, scale and translate
about the rest centroid, the way the scene's `TransformKeys` apply them. Everything below them
moves the outlines: such paths get keyframed points. Keys are kept wherever linear interpolation
between them would miss the sampled motion by more than `KEY_TOLERANCE` of the element's size
(half of it for the outlines, half for the transform).

Loop: the state at frame `op` must be the state at `ip` within KEY_TOLERANCE (the player jumps
from the one to the other); else the file is refused, unless `loop_close` blends the last 10 %
of the loop toward its start.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..errors import SceneError
from ..names import unique_name
from ..polygon import area_centroid, signed_area
from ..scene import Container, ContainerKeys, Element, PathKey, TransformKeys, VectorPath
from ..svg.colour import srgb_to_linear
from ..svg.fill import fill_region, region_loops
from . import geometry
from .document import read_document
from .properties import Property, PropertyError
from .sample import (
    KEY_TOLERANCE,
    LOOP_CLOSE_FRACTION,
    close_loop,
    interpolation_weights,
    is_static,
    key_indices,
    point_keys,
    sample_times,
)
from .walk import Paint, ShapeItem, TransformNode, Walker

FLATTEN_TOLERANCE = 0.001  # chord error of flattened curves, of the element's larger side
_SHEAR = 1e-6  # a common transform with more shear than this (relative) is baked into the outlines
MAX_SAMPLED_POINTS = 20_000_000  # outline points times samples: a larger file would not fit in memory


def read_lottie(path: str | os.PathLike, *, loop_close: bool = False, flatten: bool = False) -> Element:
    """The element a Lottie file (.json, or a .lottie archive) draws; see the module docstring.

    flatten: bake what rlottie renders, frame by frame, into one keyframed outline instead
    (for files with features that cannot be mapped; see `apak_scene.lottie.baked`)."""
    path = os.fspath(path)
    if flatten:
        from .baked import read_baked_element

        return read_baked_element(path, element_name(path), loop_close=loop_close)
    animation = _Animation(path, loop_close)
    return animation.element()


def read_lottie_container(path: str | os.PathLike, *, layer: str | None = None, loop_close: bool = False) -> Container:
    """The container a Lottie file draws: its first (topmost) fill's shapes, or the fill whose
    layer, fill or shape is named `layer`; the largest loop its outline, the others its holes.
    An animated one gets its keys (`ContainerKeys`, looping)."""
    path = os.fspath(path)
    return _Animation(path, loop_close).container(layer)


def element_name(path: str) -> str:
    """The file's stem as a USD identifier ([A-Za-z_][A-Za-z0-9_]*): `turning-star.json` -> `turning_star`."""
    stem = os.path.splitext(os.path.basename(path))[0]
    name = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", stem)).strip("_") or "element"
    return "_" + name if name[0].isdigit() else name


class _Animation:
    """The file's fills sampled over the loop, in the output frame."""

    def __init__(self, path: str, loop_close: bool):
        self.path = path
        self.loop_close = loop_close
        doc = read_document(path)
        self.height = float(doc["h"])
        self.ip, self.op = float(doc["ip"]), float(doc["op"])
        walker = Walker(path, doc)
        self.paints = walker.walk()
        if not self.paints:
            raise SceneError("no filled shapes found (shape layers with fills are read)", file=path)
        scale_hint = max(float(doc["w"]), float(doc["h"]))
        self.shapes = {
            id(s): _ShapeSource(s, path, FLATTEN_TOLERANCE * scale_hint) for p in self.paints for s in p.shapes
        }
        jumps = [clock.file_frames(p.hold_times()) for p, clock in walker.properties]
        jumps += [s.item.clock.file_frames(s.hold_times()) for s in self.shapes.values()]
        self.times = sample_times(self.ip, self.op, np.concatenate([np.zeros(0), *jumps]))
        self.frames = self.ip + self.times * (self.op - self.ip)
        self._matrices: dict[int, np.ndarray] = {}

    # ------------------------------------------------------------------ evaluation

    def matrices(self, node: TransformNode) -> np.ndarray:
        if id(node) not in self._matrices:
            self._matrices[id(node)] = node.matrices(self.frames)
        return self._matrices[id(node)]

    def chain_matrix(self, chain: list[TransformNode]) -> np.ndarray:
        """(S, 3, 3): the chain (innermost first) as one map, into the output frame (y up)."""
        m = np.broadcast_to(np.eye(3), (len(self.frames), 3, 3))
        for node in chain:
            m = self.matrices(node) @ m
        flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, self.height], [0.0, 0.0, 1.0]])
        return flip @ m

    def world_controls(self, shape: ShapeItem) -> np.ndarray:
        """(S, V, 4, 2) control points of the shape in the output frame at every sample."""
        local = self.shapes[id(shape)].controls(self.frames)
        m = self.chain_matrix(shape.chain)
        return np.einsum("sij,svkj->svki", m[:, :2, :2], local) + m[:, None, None, :2, 2]

    def world_loops(self, paints: list[Paint]) -> tuple[list[list[np.ndarray]], float]:
        """Each paint's loops as (S, N, 2) points in the output frame, and the size they span."""
        segments = sum(self.shapes[id(s)].controls(self.frames[:1]).shape[1] for p in paints for s in p.shapes)
        self._check_budget(4 * segments)  # each segment's four control points, before any is flattened
        controls = [[self.world_controls(s) for s in p.shapes] for p in paints]
        every = np.concatenate([c.reshape(-1, 2) for cs in controls for c in cs])
        size = float(np.ptp(every, axis=0).max())
        if not size > 0:
            raise SceneError("the filled shapes have zero area", file=self.path)
        tol = FLATTEN_TOLERANCE * size
        counts = [[geometry.segment_counts(c, tol) for c in cs] for cs in controls]
        self._check_budget(sum(int(n.sum()) for ns in counts for n in ns))
        loops = [[geometry.flatten(c, n) for c, n in zip(cs, ns)] for cs, ns in zip(controls, counts)]
        return loops, size

    def _check_budget(self, points: int) -> None:
        total = points * len(self.times)
        if total > MAX_SAMPLED_POINTS:
            raise SceneError(
                f"{total:,} outline points over the {len(self.times)} samples of the loop; at most "
                f"{MAX_SAMPLED_POINTS:,} are read (simpler artwork, or fewer frames)",
                file=self.path,
            )

    def check_loop(self, points: list[np.ndarray], size: float) -> list[np.ndarray]:
        """The points (each (S, ...)) as a loop: checked to end where they start, or closed by blending."""
        miss = max(float(np.linalg.norm(p[-1] - p[0], axis=-1).max()) for p in points)
        if miss <= KEY_TOLERANCE * size:
            return points
        if not self.loop_close:
            raise SceneError(
                f"the last frame ({self.op:g}) differs from the first ({self.ip:g}) by {100 * miss / size:.2g} % "
                "of the element's size, so it does not loop; import it with --loop-close (loop_close=True) "
                f"to blend the last {LOOP_CLOSE_FRACTION:.0%} into the start",
                file=self.path,
            )
        return [close_loop(self.times, p, LOOP_CLOSE_FRACTION) for p in points]

    # ------------------------------------------------------------------ the element

    def element(self) -> Element:
        loops, size = self.world_loops(self.paints)
        tol = KEY_TOLERANCE * size
        common = _common_chain([s.chain for p in self.paints for s in p.shapes])
        relative = self._relative_transform(common, size) if common else None
        if relative is not None:
            inverse = np.linalg.inv(relative)
            loops = [[_apply(inverse, lp) for lp in paint_loops] for paint_loops in loops]
        flat = self.check_loop([np.concatenate(paint_loops, axis=1) for paint_loops in loops], size)
        paths = self._paths(
            flat, [[lp.shape[1] for lp in pl] for pl in loops], tol / 2 if relative is not None else tol
        )
        element = Element(name=element_name(self.path), prim_path="", paths=paths)
        if relative is not None:
            element.transform = self._transform_keys(element, relative, loops, size)
        return element

    def _relative_transform(self, common: list[TransformNode], size: float) -> np.ndarray | None:
        """(S, 3, 3) A(t) = C(t) C(0)^-1 of the shared transforms C in the output frame, or None where it is
        no scale-then-rotate (shear, a singular C(0)) or does not move at all."""
        c = self.chain_matrix(common)
        det = np.linalg.det(c[:, :2, :2])
        if abs(det[0]) <= 1e-12 or np.any(np.abs(det) <= 1e-12):
            return None
        relative = c @ np.linalg.inv(c[0])
        linear = relative[:, :2, :2]
        theta = np.arctan2(linear[:, 1, 0], linear[:, 0, 0])
        cos, sin = np.cos(theta), np.sin(theta)
        shear = cos * linear[:, 0, 1] + sin * linear[:, 1, 1]  # (R(-theta) L)[0, 1]
        if np.any(np.abs(shear) > _SHEAR * max(1.0, float(np.abs(linear).max()))):
            return None
        if np.allclose(relative, np.eye(3), atol=1e-9 * max(1.0, size)):
            return None
        return relative

    def _paths(self, flat: list[np.ndarray], counts: list[list[int]], tol: float) -> list[VectorPath]:
        used: set[str] = set()
        paths = []
        for paint, points, sizes in reversed(list(zip(self.paints, flat, counts))):
            keys = [0] if is_static(points, tol) else point_keys(self.times, points, tol)
            splits = np.cumsum(sizes)[:-1]
            path_keys = [PathKey(float(self.times[k]), np.split(points[k], splits)) for k in keys]
            path_keys = self._fill_rule(paint, path_keys)
            name = unique_name(_identifier(paint.name or paint.layer, "path"), used)
            paths.append(VectorPath(name, "", srgb_to_linear(paint.color), path_keys))
        return paths

    def _fill_rule(self, paint: Paint, keys: list[PathKey]) -> list[PathKey]:
        """Keys filled even-odd as the paths are: the same loops where even-odd and nonzero agree; a static
        path's nonzero region's loops where they do not; a moving one refused."""
        rest = keys[0].loops
        if paint.rule == "evenodd" or len(rest) < 2:
            return keys
        nonzero, evenodd = fill_region(rest, "nonzero"), fill_region(rest, "evenodd")
        if nonzero.symmetric_difference(evenodd).area <= 1e-6 * max(nonzero.area, 1e-300):
            return keys
        if len(keys) == 1:
            return [PathKey(0.0, region_loops(nonzero))]
        raise SceneError(
            "its shapes overlap under the nonzero fill rule and move; only even-odd or non-overlapping "
            "shapes can be keyframed",
            file=self.path,
            prim=paint.where,
        )

    def _transform_keys(self, element: Element, relative: np.ndarray, loops, size: float) -> TransformKeys:
        # The pivot SceneBuilder turns an element about (apak_scene.author.rest_centroid).
        c = area_centroid(lp for p in element.paths for lp in p.rest_loops)
        linear = relative[:, :2, :2]
        theta = np.unwrap(np.arctan2(linear[:, 1, 0], linear[:, 0, 0]))
        cos, sin = np.cos(theta), np.sin(theta)
        sx = cos * linear[:, 0, 0] + sin * linear[:, 1, 0]
        sy = -sin * linear[:, 0, 1] + cos * linear[:, 1, 1]
        # x' = L x + b = L (x - c) + c + d, so d = b + L c - c.
        d = relative[:, :2, 2] + np.einsum("sij,j->si", linear, c) - c
        params = np.column_stack([np.degrees(theta), sx, sy, d])
        rest = np.concatenate([lp[0] for pl in loops for lp in pl])
        lo, hi = rest.min(axis=0), rest.max(axis=0)
        probes = np.array([lo, hi, [lo[0], hi[1]], [hi[0], lo[1]], c])
        truth = _transformed(params, probes, c)
        miss = float(np.linalg.norm(truth[-1] - truth[0], axis=-1).max())
        if miss > KEY_TOLERANCE * size:
            if not self.loop_close:
                self.check_loop([truth], size)  # refuses, with the one line
            # Toward the start turned by whole turns as far as the loop turns, not wound back.
            target = params[0].copy()
            target[0] += np.round((params[-1, 0] - params[0, 0]) / 360.0) * 360.0
            params = close_loop(self.times, params, LOOP_CLOSE_FRACTION, target)
            truth = _transformed(params, probes, c)

        def error(i: int, j: int) -> np.ndarray:
            w = interpolation_weights(self.times, i, j)[:, None]
            guess = _transformed((1.0 - w) * params[i] + w * params[j], probes, c)
            return np.linalg.norm(guess - truth[i + 1 : j], axis=2).max(axis=1)

        keys = key_indices(self.times, error, KEY_TOLERANCE * size / 2)
        rows = np.column_stack([self.times[keys], params[keys]])
        return TransformKeys(rotate=rows[:, [0, 1]], scale=rows[:, [0, 2, 3]], translate=rows[:, [0, 4, 5]])

    # ------------------------------------------------------------------ the container

    def container(self, name: str | None) -> Container:
        if name is None:
            paint = self.paints[0]
        else:
            found = [p for p in self.paints if name in p.names()]
            if not found:
                raise SceneError(f"no layer, fill or shape named '{name}' paints anything", file=self.path)
            paint = found[0]
        (loops,), size = self.world_loops([paint])
        loops = self.check_loop(loops, size)
        areas = [signed_area(lp[0]) for lp in loops]
        order = sorted(range(len(loops)), key=lambda k: -abs(areas[k]))
        # The outline counter-clockwise, the holes clockwise, every key turned as the first.
        oriented = [loops[k] if (areas[k] > 0) == (n == 0) else loops[k][:, ::-1] for n, k in enumerate(order)]
        points = np.concatenate(oriented, axis=1)
        tol = KEY_TOLERANCE * size
        sizes = [lp.shape[1] for lp in oriented]
        if is_static(points, tol):
            outer, *holes = [lp[0] for lp in oriented]
            return Container(prim_path="", outer=outer, holes=holes)
        keys = point_keys(self.times, points, tol)[:-1]  # t = 1 is t = 0 again: the keys loop
        splits = np.cumsum(sizes)[:-1]
        per_key = [np.split(points[k], splits) for k in keys]
        outer = np.stack([loops_k[0] for loops_k in per_key])
        holes = [np.stack([loops_k[h] for loops_k in per_key]) for h in range(1, len(sizes))]
        for k, loops_k in enumerate(per_key):
            if signed_area(loops_k[0]) <= 0:
                raise SceneError(
                    f"the container's outline turns inside out at t = {self.times[keys[k]]:.3g}",
                    file=self.path,
                    prim=paint.where,
                )
        container_keys = ContainerKeys(times=self.times[keys].copy(), outer=outer, holes=holes, periodic=True)
        return Container(prim_path="", outer=outer[0], holes=[h[0] for h in holes], keys=container_keys)


class _ShapeSource:
    """A shape item's own properties, parsed once, evaluated as cubics at the sample frames."""

    def __init__(self, shape: ShapeItem, path: str, tol_local: float):
        self.item = shape
        item = shape.item
        kind = item["ty"]
        self.kind = kind
        self.properties: list[Property] = []
        try:
            if kind == "sh":
                self.path_property = geometry.ShapeProperty(item.get("ks", {}), "path", tol_local)
            elif kind in ("el", "rc"):
                self.p = self._prop(item.get("p"), 2, [0.0, 0.0], "position")
                self.s = self._prop(item.get("s"), 2, None, "size")
                self.r = self._prop(item.get("r"), 1, 0.0, "roundness")
            else:
                self.p = self._prop(item.get("p"), 2, [0.0, 0.0], "position")
                self.outer_radius = self._prop(item.get("or"), 1, None, "outer radius")
                self.inner_radius = self._prop(item.get("ir"), 1, 0.0, "inner radius")
                self.outer_round = self._prop(item.get("os"), 1, 0.0, "outer roundness")
                self.inner_round = self._prop(item.get("is"), 1, 0.0, "inner roundness")
                self.rotation = self._prop(item.get("r"), 1, 0.0, "rotation")
                points = self._prop(item.get("pt"), 1, None, "points")
                if points.animated and np.any(points.values != points.values[0]):
                    raise PropertyError("an animated point count")
                self.points = geometry.check_points(float(points.values[0, 0]), "points")
                self.star = item.get("sy", 1) != 2
        except PropertyError as exc:
            raise SceneError(str(exc), file=path, prim=shape.where) from None

    def _prop(self, prop, dims: int, default, what: str) -> Property:
        p = Property(prop, dims, default, what=what)
        self.properties.append(p)
        return p

    def hold_times(self) -> np.ndarray:
        if self.kind == "sh":
            return self.path_property.hold_times()
        return np.concatenate([np.zeros(0), *(p.hold_times() for p in self.properties)])

    def controls(self, frames: np.ndarray) -> np.ndarray:
        f = self.item.clock.local(frames)
        if self.kind == "sh":
            return self.path_property.at(f)
        if self.kind == "el":
            return geometry.ellipse_controls(self.p.at(f), self.s.at(f))
        if self.kind == "rc":
            return geometry.rectangle_controls(self.p.at(f), self.s.at(f), self.r.at(f)[:, 0])
        return geometry.polystar_controls(
            self.p.at(f),
            self.outer_radius.at(f)[:, 0],
            self.inner_radius.at(f)[:, 0],
            self.outer_round.at(f)[:, 0],
            self.inner_round.at(f)[:, 0],
            self.rotation.at(f)[:, 0],
            self.points,
            self.star,
        )


def _common_chain(chains: list[list[TransformNode]]) -> list[TransformNode]:
    """The outermost transforms every chain shares (innermost first, as chains are)."""
    shortest = min(len(c) for c in chains)
    shared = 0
    while shared < shortest and all(c[-1 - shared] is chains[0][-1 - shared] for c in chains):
        shared += 1
    return chains[0][len(chains[0]) - shared :] if shared else []


def _apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(S, 3, 3) maps applied to (S, N, 2) points, sample by sample."""
    return np.einsum("sij,snj->sni", m[:, :2, :2], points) + m[:, None, :2, 2]


def _transformed(params: np.ndarray, probes: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """(S, P, 2): probes scaled (sx, sy), rotated (degrees CCW) about the pivot, then translated."""
    theta = np.radians(params[:, 0])
    cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
    x = (probes[None, :, 0] - pivot[0]) * params[:, 1:2]
    y = (probes[None, :, 1] - pivot[1]) * params[:, 2:3]
    return np.stack(
        [cos * x - sin * y + pivot[0] + params[:, 3:4], sin * x + cos * y + pivot[1] + params[:, 4:5]], axis=-1
    )


def _identifier(text: str, fallback: str) -> str:
    name = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", text.strip())).strip("_") or fallback
    return "_" + name if name[0].isdigit() else name
