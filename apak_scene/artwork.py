"""Procedural artwork for the built-in elements and containers.

Each element function returns a `scene.Element` with its scripted animation:
keyframed outlines (tails, mouths, wings, a travelling wave) or transform
keys (rotation, scale). Every animation is loop-friendly: its t = 1 state
equals its t = 0 state. Element units are arbitrary (about 2 units across);
the solver normalises each element to its unit square. Containers are in
scene units, centred on the origin unless told otherwise; `pulsing` and
`swimming_fish_container` are animated ones (scene.ContainerKeys, looping).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .polygon import signed_area
from .scene import Container, ContainerKeys, Element, PathKey, TransformKeys, VectorPath

# Key times for cyclic outline animation; the last equals the first.
CYCLE_T = (0.0, 0.25, 0.5, 0.75, 1.0)


def _ccw(loop: np.ndarray) -> np.ndarray:
    loop = np.asarray(loop, dtype=np.float64)
    return loop if signed_area(loop) > 0 else loop[::-1].copy()


def _ellipse(cx, cy, rx, ry, n, a0=0.0, a1=2 * np.pi, endpoint=False) -> np.ndarray:
    a = np.linspace(a0, a1, n, endpoint=endpoint)
    return np.column_stack([cx + rx * np.cos(a), cy + ry * np.sin(a)])


def _subdivide(corners, per_edge: int) -> np.ndarray:
    """A closed polygon through `corners`, each edge split into `per_edge` pieces."""
    c = np.asarray(corners, dtype=np.float64)
    out = []
    for i in range(len(c)):
        p, q = c[i], c[(i + 1) % len(c)]
        for k in range(per_edge):
            out.append(p + (q - p) * k / per_edge)
    return np.array(out)


def _rot(points, angle_deg, center=(0.0, 0.0)) -> np.ndarray:
    a = np.radians(angle_deg)
    c, s = np.cos(a), np.sin(a)
    p = np.asarray(points, dtype=np.float64) - center
    return np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]]) + center


def _bend(points, angle_deg, x0, length) -> np.ndarray:
    """Bend the part of a shape behind x0 (x < x0) about (x0, 0), more the farther back: a swimming tail."""
    p = np.asarray(points, dtype=np.float64).copy()
    for i, (x, y) in enumerate(p):
        w = np.clip((x0 - x) / length, 0.0, 1.0) ** 1.5
        if w > 0:
            p[i] = _rot([[x, y]], angle_deg * w, (x0, 0.0))[0]
    return p


def _path(name, color, keys) -> VectorPath:
    return VectorPath(
        name=name,
        prim_path="",
        color=np.asarray(color, dtype=np.float64),
        keys=[PathKey(float(t), [np.asarray(lp, dtype=np.float64) for lp in loops]) for t, loops in keys],
    )


def _static(name, color, loops) -> VectorPath:
    return _path(name, color, [(0.0, loops)])


def _cycle(amplitude: float) -> list[float]:
    """Angles at CYCLE_T for one back-and-forth swing: 0, +a, 0, -a, 0."""
    return [amplitude * np.sin(2 * np.pi * t) for t in CYCLE_T]


# --------------------------------------------------------------------------- elements


def _fish_outline(body_rx, body_ry, tail_len, tail_h, n_body=40) -> np.ndarray:
    """Side view, nose at +x: body arc from the nose round the top to the tail root, tail, bottom arc back."""
    root = np.radians(160)
    top = _ellipse(0, 0, body_rx, body_ry, n_body // 2, 0.0, root, endpoint=True)
    bottom = _ellipse(0, 0, body_rx, body_ry, n_body // 2, 2 * np.pi - root, 2 * np.pi, endpoint=False)
    xr = body_rx * np.cos(root)
    tail = np.array(
        [
            [xr - 0.35 * tail_len, 0.45 * tail_h],
            [xr - tail_len, tail_h],
            [xr - 0.75 * tail_len, 0.0],
            [xr - tail_len, -tail_h],
            [xr - 0.35 * tail_len, -0.45 * tail_h],
        ]
    )
    return _ccw(np.vstack([top, tail, bottom]))


def fish(name: str = "fish", color=(0.95, 0.55, 0.15), eye_color=(0.1, 0.1, 0.15)) -> Element:
    """A fish whose tail flicks left and right (keyframed outline, 5 keys, loops)."""
    body = _fish_outline(1.0, 0.5, 0.8, 0.55)
    keys = [(t, [_bend(body, a, -0.2, 1.6)]) for t, a in zip(CYCLE_T, _cycle(18.0))]
    eye = _ellipse(0.55, 0.12, 0.09, 0.09, 16)
    return Element(name=name, prim_path="", paths=[_path("body", color, keys), _static("eye", eye_color, [eye])])


def _on_ellipse(x, rx, ry, top: bool) -> np.ndarray:
    y = ry * np.sqrt(max(0.0, 1.0 - (x / rx) ** 2))
    return np.array([x, y if top else -y])


def _with_fin(arc: np.ndarray, x_a: float, x_b: float, tip, rx: float, ry: float, top: bool) -> np.ndarray:
    """Replace the stretch of an x-monotone ellipse arc between x_a and x_b (in arc order) by a fin."""
    lo, hi = min(x_a, x_b), max(x_a, x_b)
    keep = (arc[:, 0] < lo) | (arc[:, 0] > hi)
    first = int(np.argmin(keep)) if not keep.all() else len(arc)
    fin = np.array([_on_ellipse(x_a, rx, ry, top), tip, _on_ellipse(x_b, rx, ry, top)])
    return np.vstack([arc[:first][keep[:first]], fin, arc[first:][keep[first:]]])


def shark(name: str = "shark", color=(0.45, 0.5, 0.6), eye_color=(0.05, 0.05, 0.05)) -> Element:
    """A long shark with dorsal and pectoral fins; slow tail sweep (keyframed outline, loops)."""
    rx, ry = 1.6, 0.32
    n = 24
    root = np.radians(165)
    # nose -> top arc (x decreasing) with a dorsal fin -> tail -> bottom arc (x increasing) with a pectoral fin
    top = _ellipse(0, 0, rx, ry, n, 0.0, root, endpoint=True)
    top = _with_fin(top, 0.25, -0.35, (-0.3, 0.85), rx, ry, True)
    bottom = _ellipse(0, 0, rx, ry, n, 2 * np.pi - root, 2 * np.pi, endpoint=False)
    bottom = _with_fin(bottom, 0.15, 0.55, (-0.1, -0.7), rx, ry, False)
    xr = rx * np.cos(root)
    tail = np.array([[xr - 0.2, 0.12], [xr - 0.75, 0.7], [xr - 0.5, 0.0], [xr - 0.65, -0.45], [xr - 0.2, -0.1]])
    body = _ccw(np.vstack([top, tail, bottom]))
    keys = [(t, [_bend(body, a, -0.6, 1.8)]) for t, a in zip(CYCLE_T, _cycle(12.0))]
    eye = _ellipse(1.05, 0.08, 0.06, 0.06, 12)
    return Element(name=name, prim_path="", paths=[_path("body", color, keys), _static("eye", eye_color, [eye])])


def _pacman_outline(mouth_deg: float, n_arc: int = 18) -> np.ndarray:
    """A round body with a wedge mouth of half-angle mouth_deg at +x and a tail fin at -x."""
    m = np.radians(mouth_deg)
    gap = np.radians(22)  # where the tail joins, either side of 180 degrees
    upper = _ellipse(0, 0, 1.0, 1.0, n_arc, m, np.pi - gap, endpoint=True)
    lower = _ellipse(0, 0, 1.0, 1.0, n_arc, np.pi + gap, 2 * np.pi - m, endpoint=True)
    tail = np.array([[-1.35, 0.65], [-1.2, 0.0], [-1.35, -0.65]])
    corner = np.array([[0.12, 0.0]])
    return _ccw(np.vstack([corner, upper, tail, lower]))


def pacman_fish(name: str = "pacman_fish", color=(0.98, 0.85, 0.1), eye_color=(0.1, 0.1, 0.1)) -> Element:
    """A round fish whose mouth opens and closes (keyframed outline, loops)."""
    mouths = [40.0, 22.0, 4.0, 22.0, 40.0]
    keys = [(t, [_pacman_outline(m)]) for t, m in zip(CYCLE_T, mouths)]
    eye = _ellipse(0.25, 0.55, 0.11, 0.11, 16)
    return Element(name=name, prim_path="", paths=[_path("body", color, keys), _static("eye", eye_color, [eye])])


def star(
    points: int = 5,
    direction: int = +1,
    *,
    name: str | None = None,
    pulsate: bool = False,
    color=(1.0, 0.82, 0.1),
    inner: float = 0.45,
    pulse_phase: float = 0.0,
) -> Element:
    """A star that turns 360/points degrees over the animation (seamless, by symmetry).

    direction +1 turns counter-clockwise, -1 clockwise; pulsate adds scale keys 1 -> 1.15 -> 1
    (pulse_phase 0.5: 1.15 -> 1 -> 1.15, so neighbours can breathe in turn)."""
    if points < 3:
        raise ValueError("a star needs at least 3 points")
    corners = []
    for k in range(2 * points):
        r = 1.0 if k % 2 == 0 else inner
        a = np.pi / 2 + np.pi * k / points
        corners.append([r * np.cos(a), r * np.sin(a)])
    per_edge = max(2, int(np.ceil(40 / (2 * points))))
    outline = _ccw(_subdivide(corners, per_edge))
    sign = 1.0 if direction >= 0 else -1.0
    tk = TransformKeys(rotate=np.array([[0.0, 0.0], [1.0, sign * 360.0 / points]]))
    if pulsate:
        lo, hi = (1.15, 1.0) if round(float(pulse_phase) % 1.0, 6) == 0.5 else (1.0, 1.15)
        if lo == 1.0 and float(pulse_phase) % 1.0 != 0.0:
            raise ValueError("pulse_phase must be 0 or 0.5")
        tk.scale = np.array([[0.0, lo, lo], [0.5, hi, hi], [1.0, lo, lo]])
    return Element(
        name=name or f"star{points}_{'ccw' if sign > 0 else 'cw'}",
        prim_path="",
        paths=[_static("body", color, [outline])],
        transform=tk,
    )


def penguin(
    name: str = "penguin", color=(0.08, 0.08, 0.12), belly_color=(0.95, 0.95, 0.95), beak_color=(1.0, 0.6, 0.1)
) -> Element:
    """A standing penguin, front view, that waddles (rotate keys 0, +8, 0, -8, 0 degrees)."""
    # Silhouette: head on top of a pear-shaped body, flippers, two feet.
    a = np.linspace(0, 2 * np.pi, 56, endpoint=False)
    r_x = 0.62 + 0.12 * np.cos(a - np.pi / 2) ** 2
    x = r_x * np.cos(a) * (1.0 - 0.35 * np.clip(np.sin(a), 0, 1) ** 2)
    y = 1.0 * np.sin(a) - 0.1
    body = np.column_stack([x, y])
    # flippers: push points near the sides out and down
    for i, ang in enumerate(a):
        for side in (0.0, np.pi):
            d = np.angle(np.exp(1j * (ang - side - (0.25 if side == np.pi else -0.25))))
            if abs(d) < 0.3:
                body[i, 0] += (0.3 - abs(d)) * (1 if side == 0 else -1) * 0.9
                body[i, 1] -= (0.3 - abs(d)) * 0.6
    # feet: flatten the bottom into two toes
    bottom = np.sin(a) < -0.9
    body[bottom, 1] = -1.12 - 0.04 * np.cos(6 * a[bottom])
    body = _ccw(body)
    belly = _ellipse(0.0, -0.3, 0.38, 0.58, 32)
    beak = _ccw(np.array([[-0.1, 0.52], [0.1, 0.52], [0.0, 0.36]]))
    beak = _ccw(_subdivide(beak, 3))
    eyes_l = _ellipse(-0.16, 0.66, 0.05, 0.05, 10)
    eyes_r = _ellipse(0.16, 0.66, 0.05, 0.05, 10)
    tk = TransformKeys(rotate=np.array([[t, a_] for t, a_ in zip(CYCLE_T, _cycle(8.0))]))
    return Element(
        name=name,
        prim_path="",
        paths=[
            _static("body", color, [body]),
            _static("belly", belly_color, [belly]),
            _static("beak", beak_color, [beak]),
            _static("eyes", belly_color, [eyes_l, eyes_r]),
        ],
        transform=tk,
    )


def _bird_outline(wing: float) -> np.ndarray:
    """Side view of a bird, beak at +x; wing tip height `wing` (about -0.1 down .. 1.0 up)."""
    rx, ry = 0.75, 0.3

    def back(x):  # the body's top line
        return _on_ellipse(x, rx, ry, True)

    head = _ellipse(0.62, 0.16, 0.22, 0.22, 9, np.radians(25), np.radians(150), endpoint=True)
    lift = max(wing, 0.0)
    wing_pts = np.array(
        [
            back(0.22),
            [0.02, 0.34 + 0.45 * lift],
            [-0.5, max(0.36 + 0.9 * wing, 0.38)],
            [-0.3, max(0.3 + 0.35 * wing, 0.31)],
        ]
    )
    back_pts = np.array([back(x) for x in np.linspace(-0.42, -0.65, 3)])
    tail = np.array([[-0.78, 0.1], [-1.2, 0.28], [-1.05, 0.0], [-1.2, -0.22], [-0.78, -0.1]])
    belly = np.array([_on_ellipse(x, rx, ry, False) for x in np.linspace(-0.65, 0.65, 12)])
    beak = np.array([[0.8, 0.02], [1.12, 0.1], [0.83, 0.2]])
    top_line = np.array([back(x) for x in np.linspace(0.42, 0.32, 2)])
    pts = np.vstack([beak, head, top_line, wing_pts, back_pts, tail, belly])
    return _ccw(pts)


def bird(name: str = "bird", color=(0.2, 0.45, 0.85), eye_color=(1.0, 1.0, 1.0)) -> Element:
    """A flying bird whose wing flaps up and down (keyframed outline, loops)."""
    wings = [1.0, 0.45, -0.1, 0.45, 1.0]
    keys = [(t, [_bird_outline(w)]) for t, w in zip(CYCLE_T, wings)]
    n = {len(lp[0]) for _, lp in keys}
    if len(n) != 1:  # outline topology must not change between keys
        raise AssertionError("bird keys differ in point count")
    eye = _ellipse(0.58, 0.12, 0.05, 0.05, 10)
    return Element(name=name, prim_path="", paths=[_path("body", color, keys), _static("eye", eye_color, [eye])])


def _snake_outline(
    phase: float, n: int = 30, length: float = 3.0, width: float = 0.22, amplitude: float = 0.28
) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    x = (s - 0.5) * length
    y = amplitude * np.sin(2 * np.pi * (1.25 * s) - phase)
    dx = np.gradient(x)
    dy = np.gradient(y)
    norm = np.hypot(dx, dy)
    nx, ny = -dy / norm, dx / norm
    w = width * np.clip(np.minimum(s / 0.15, 1.0), 0.05, 1.0)  # tapered tail at s = 0
    w[-1] *= 0.7
    left = np.column_stack([x + nx * w, y + ny * w])
    right = np.column_stack([x - nx * w, y - ny * w])
    head_a = np.arctan2(dy[-1], dx[-1])
    head = _ellipse(x[-1], y[-1], width * 1.4, width * 1.4, 9, head_a - np.pi / 2, head_a + np.pi / 2, endpoint=True)[
        1:-1
    ]
    return _ccw(np.vstack([right, head, left[::-1]]))


def snake(name: str = "snake", color=(0.3, 0.7, 0.25)) -> Element:
    """A snake with a wave travelling along its body (keyframed outline, one period, loops)."""
    keys = [(t, [_snake_outline(2 * np.pi * t)]) for t in CYCLE_T]
    return Element(name=name, prim_path="", paths=[_path("body", color, keys)])


def circle(name: str = "circle", n: int = 40, color=(0.85, 0.3, 0.35)) -> Element:
    """A static disc."""
    return Element(name=name, prim_path="", paths=[_static("body", color, [_ellipse(0, 0, 1.0, 1.0, n)])])


def beam(
    name: str = "beam", length: float = 4.0, width: float = 0.5, color=(0.6, 0.6, 0.65), direction: int = +1
) -> Element:
    """A long bar that turns a full 360 degrees about its centre over the animation (the "blender" of
    Fig. 17); direction +1 counter-clockwise, -1 clockwise. Four keys, so the turn is linear and the
    interpolated angle never takes the short way round."""
    L, W = length / 2, width / 2
    outline = _ccw(_subdivide([[-L, -W], [L, -W], [L, W], [-L, W]], 10))
    sign = 1.0 if direction >= 0 else -1.0
    tk = TransformKeys(rotate=np.array([[t, sign * 360.0 * t] for t in (0.0, 0.25, 0.5, 0.75, 1.0)]))
    return Element(name=name, prim_path="", paths=[_static("body", color, [outline])], transform=tk)


def _smoothstep(t: np.ndarray | float, a: float, b: float):
    u = np.clip((np.asarray(t, dtype=np.float64) - a) / (b - a), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _penguin_giraffe_outline() -> np.ndarray:
    """Front view of a penguin, symmetric about x = 0, about 2.4 tall.

    Read upside down it is a giraffe's head seen from the front: the two feet are its ossicones,
    the flippers (hanging down and out from the lower body) its ears, the wide lower body its
    skull and the small round head, on a narrow neck, its muzzle."""
    right = []
    head_c, head_r = np.array([0.0, 0.78]), 0.34
    for a in np.radians(np.linspace(90.0, -40.0, 8)):  # head, top to the neck
        right.append(head_c + head_r * np.array([np.cos(a), np.sin(a)]))
    body_c, body_rx, body_ry = np.array([0.0, -0.25]), 0.6, 0.75

    def body(deg):
        a = np.radians(deg)
        return body_c + np.array([body_rx * np.cos(a), body_ry * np.sin(a)])

    for deg in (62.0, 45.0, 30.0, 15.0):  # neck to shoulder to the flipper root
        right.append(body(deg))
    # flipper: upper edge out and down to a rounded tip, lower edge back to the body
    right += [
        np.array(p)
        for p in (
            (0.72, -0.2),
            (0.85, -0.42),
            (0.95, -0.64),
            (0.99, -0.79),
            (0.955, -0.9),
            (0.87, -0.84),
            (0.76, -0.66),
            (0.66, -0.5),
        )
    ]
    for deg in (-22.0, -35.0, -48.0):  # lower body, flipper root to the foot
        right.append(body(deg))
    # foot: a short stalk ending in a round knob (upside down: an ossicone)
    knob_c, knob_r = np.array([0.25, -1.08]), 0.13
    for a in np.radians(np.linspace(40.0, -200.0, 9)):
        right.append(knob_c + knob_r * np.array([np.cos(a), np.sin(a)]))
    right.append(np.array([0.08, -1.0]))
    half = np.array(right)
    left = half[::-1].copy()
    left[:, 0] *= -1
    # drop the points on the axis from the mirrored half (top of the head)
    left = left[np.abs(left[:, 0]) > 1e-9]
    centre_bottom = np.array([[0.0, -0.98]])
    return _ccw(np.vstack([half, centre_bottom, left]))


def penguin_giraffe(
    name: str = "penguin_giraffe",
    color=(0.1, 0.1, 0.14),
    belly_color=(0.97, 0.93, 0.8),
    feet_color=(1.0, 0.62, 0.15),
    direction: int = +1,
) -> Element:
    """A penguin that turns upside down into a giraffe's head and back (the illusion of Fig. 12).

    It stands still, turns half a turn in place (t = 0.1 .. 0.4, eased), holds upside down as the
    giraffe (t = 0.4 .. 0.6), turns the second half (t = 0.6 .. 0.9) and stands again, so the loop
    closes on the same pose (360 degrees = 0). direction +1 turns counter-clockwise."""
    body = _penguin_giraffe_outline()
    belly = _ccw(np.vstack([_ellipse(0.0, -0.3, 0.38, 0.56, 28, np.radians(-90), np.radians(270))]))
    feet = [_ellipse(x, -1.08, 0.085, 0.085, 12) for x in (-0.25, 0.25)]
    beak = _ccw(_subdivide([[-0.09, 0.66], [0.09, 0.66], [0.0, 0.5]], 3))
    eyes = [_ellipse(x, 0.84, 0.055, 0.055, 10) for x in (-0.13, 0.13)]
    t = np.round(np.linspace(0.0, 1.0, 21), 12)
    angle = 180.0 * (_smoothstep(t, 0.1, 0.4) + _smoothstep(t, 0.6, 0.9)) * (1.0 if direction >= 0 else -1.0)
    tk = TransformKeys(rotate=np.column_stack([t, angle]))
    return Element(
        name=name,
        prim_path="",
        paths=[
            _static("body", color, [body]),
            _static("belly", belly_color, [belly]),
            _static("feet", feet_color, feet),
            _static("beak", feet_color, [beak]),
            _static("eyes", belly_color, eyes),
        ],
        transform=tk,
    )


def _lock_outline(
    sway: float, width: float = 0.42, curl: float = 1.7, s0: float = 0.0, s1: float = 1.0, n: int = 20, cap: bool = True
) -> np.ndarray:
    """A lock of hair / flame along +x: round base near x = -1, tapering to a tip that curls up.

    sway (radians) bends the whole lock, more towards the tip. The part s0..s1 of it (for highlights)."""
    length = 2.0
    s_all = np.linspace(0.0, 1.0, 401)
    theta = curl * s_all**2.5 + sway * s_all**1.5
    ds = length / (len(s_all) - 1)
    x = -1.0 + np.concatenate([[0.0], np.cumsum(np.cos(theta[:-1]) * ds)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(theta[:-1]) * ds)])
    s = np.linspace(s0, s1, n)
    cx, cy, th = np.interp(s, s_all, x), np.interp(s, s_all, y), np.interp(s, s_all, theta)
    w = width * (1.0 - s) ** 1.1
    nx, ny = -np.sin(th), np.cos(th)
    upper = np.column_stack([cx + nx * w, cy + ny * w])
    lower = np.column_stack([cx - nx * w, cy - ny * w])
    if s1 >= 1.0:  # the tip is one point
        upper, lower = upper[:-1], lower[:-1]
        tip = np.array([[cx[-1], cy[-1]]])
    else:
        tip = np.column_stack([cx[-1] + np.cos(th[-1]) * w[-1] * 0.5, cy[-1] + np.sin(th[-1]) * w[-1] * 0.5])
    a0 = th[0]
    if cap:  # a round base: a half circle of radius w[0] behind the start
        angles = a0 + np.linspace(np.pi / 2, 3 * np.pi / 2, 9)[1:-1]
        base = np.column_stack([cx[0] + w[0] * np.cos(angles), cy[0] + w[0] * np.sin(angles)])
    else:
        base = np.column_stack([cx[0] - np.cos(a0) * w[0] * 0.5, cy[0] - np.sin(a0) * w[0] * 0.5])
    # counter-clockwise: along the lower edge to the tip, back along the upper edge, round the base
    return _ccw(np.vstack([lower, tip, upper[::-1], base]))


def mane_lock(
    name: str = "mane_lock",
    color=(0.8, 0.43, 0.12),
    highlight_color=(0.97, 0.7, 0.3),
    sway_deg: float = 20.0,
    curl_deg: float = 97.0,
) -> Element:
    """A curled lock of a lion's mane (a flame), pointing along +x, that sways from side to side.

    Keyframed outline, 5 keys (sway 0, +a, 0, -a, 0), loops. The tip curls by curl_deg (positive:
    towards +y). With orientation "field" in a radial field its tip points away from the centre."""
    sway, curl = np.radians(sway_deg), np.radians(curl_deg)
    angles = [0.0, sway, 0.0, -sway, 0.0]
    body = [(t, [_lock_outline(a, curl=curl)]) for t, a in zip(CYCLE_T, angles)]
    streak = [
        (t, [_lock_outline(a, width=0.14, curl=curl, s0=0.08, s1=0.78, n=12, cap=False)])
        for t, a in zip(CYCLE_T, angles)
    ]
    return Element(
        name=name, prim_path="", paths=[_path("body", color, body), _path("highlight", highlight_color, streak)]
    )


ELEMENTS = {
    "fish": fish,
    "shark": shark,
    "pacman_fish": pacman_fish,
    "star": star,
    "penguin": penguin,
    "bird": bird,
    "snake": snake,
    "circle": circle,
    "beam": beam,
    "penguin_giraffe": penguin_giraffe,
    "mane_lock": mane_lock,
}


# --------------------------------------------------------------------------- containers


def circle_container(radius: float = 250.0, n: int = 96, center=(0.0, 0.0)) -> Container:
    """A disc container."""
    return Container(prim_path="", outer=_ellipse(center[0], center[1], radius, radius, n))


def annulus_container(r_out: float = 250.0, r_in: float = 90.0, n: int = 96, center=(0.0, 0.0)) -> Container:
    """A ring: disc of radius r_out with a round hole of radius r_in."""
    if not 0 < r_in < r_out:
        raise ValueError("need 0 < r_in < r_out")
    hole = _ellipse(center[0], center[1], r_in, r_in, max(24, n // 2))[::-1].copy()
    return Container(prim_path="", outer=_ellipse(center[0], center[1], r_out, r_out, n), holes=[hole])


def rectangle_container(
    width: float = 500.0, height: float = 400.0, per_side: int = 16, center=(0.0, 0.0)
) -> Container:
    """An axis-aligned rectangle, each side split into `per_side` edges."""
    w, h = width / 2, height / 2
    cx, cy = center
    corners = [[cx - w, cy - h], [cx + w, cy - h], [cx + w, cy + h], [cx - w, cy + h]]
    return Container(prim_path="", outer=_ccw(_subdivide(corners, per_side)))


def lion_container(size: float = 250.0, n: int = 144, center=(0.0, 0.0)) -> Container:
    """A lion's head for the mane (Fig. 14): a tufted round mane, fuller below the chin, with the face
    (a rounded shield with two ears) as the hole. Mirror-symmetric about the vertical line x = center x,
    point for point (n even), so it can be packed with mirror "x"."""
    from shapely.geometry import Point, Polygon

    if n % 4:
        raise ValueError("n must be a multiple of 4 (for exact mirror symmetry)")
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    # even harmonics of cos and any of sin are symmetric under a -> pi - a (x -> -x)
    r = 1.0 + 0.035 * np.cos(14 * a) - 0.06 * np.sin(a)
    outer = np.column_stack([np.cos(a) * r, 0.98 * np.sin(a) * r])
    outer *= size / np.abs(outer).max(axis=0).max()
    # face: an ellipse narrowing towards the chin, and two round ears on top
    b = np.linspace(0.0, 2 * np.pi, 96, endpoint=False)
    fy = np.sin(b)
    fx = np.cos(b) * (1.0 - 0.28 * np.clip(-fy, 0.0, 1.0) ** 1.5)
    face = Polygon(np.column_stack([0.42 * fx, 0.5 * fy - 0.04]))
    ears = [Point(sx * 0.32, 0.36).buffer(0.13, quad_segs=8) for sx in (-1.0, 1.0)]
    head = face.union(ears[0]).union(ears[1]).simplify(1e-4)
    hole = np.asarray(head.exterior.coords)[:-1] * size
    hole = hole[::-1] if signed_area(hole) > 0 else hole
    c = np.asarray(center, dtype=np.float64)
    return Container(prim_path="", outer=_ccw(outer) + c, holes=[np.ascontiguousarray(hole) + c])


def heart_container(size: float = 250.0, n: int = 120, center=(0.0, 0.0)) -> Container:
    """A heart (the classic 16 sin^3 curve), about 2 * size across."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x = 16 * np.sin(a) ** 3
    y = 13 * np.cos(a) - 5 * np.cos(2 * a) - 2 * np.cos(3 * a) - np.cos(4 * a)
    pts = np.column_stack([x, y + 2.5]) * (size / 16.5) + np.asarray(center, dtype=np.float64)
    return Container(prim_path="", outer=_ccw(pts))


# --------------------------------------------------------------------------- animated containers


def _centroid(loop: np.ndarray) -> np.ndarray:
    """Area centroid of a closed loop (first point not repeated).

    Its sums are exactly rounded (math.fsum): numpy's sums take another order on another CPU's
    vector units, and a symmetric container's centroid, 0 up to rounding, then leaves other
    1e-16 residues in the examples make_examples.py writes (tests compare those files byte for byte)."""
    x, y = loop[:, 0], loop[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    twice_area = math.fsum(cross)
    return np.array([math.fsum((x + xn) * cross), math.fsum((y + yn) * cross)]) / (3.0 * twice_area)


def _animated(container: Container, times: np.ndarray, shape_at) -> Container:
    """`container` animated, looping: its outer loop and holes at each of `times` are shape_at(t, loop)
    (a map of one loop's points); its rest shape becomes the shape at t = 0, its other fields stay."""
    outer = np.stack([shape_at(t, container.outer) for t in times])
    holes = [np.stack([shape_at(t, h) for t in times]) for h in container.holes]
    keys = ContainerKeys(times=np.asarray(times, dtype=np.float64), outer=outer, holes=holes, periodic=True)
    rest_outer, rest_holes = keys.at(0.0)
    return replace(container, outer=rest_outer, holes=rest_holes, keys=keys)


def pulsing(container: Container, keys: int = 16, area_change: float = 0.15, beats: int = 2) -> Container:
    """`container` (its shape at t = 0) beating like a heart, `beats` times per loop: scaled about its
    outer loop's centroid so that its area swings between its rest area (at t = 0) and (1 + area_change)
    times it.

    At key k (t = k / keys) the area is the rest area times 1 + area_change * (1 - cos(2 pi beats t)) / 2,
    so with keys a multiple of 2 * beats, keys sit on the rest shape and on the full swell. Between keys
    the scale is linear, so the shape stays the same shape, only its size changes."""
    if beats < 1 or keys < 2 * beats:
        raise ValueError(f"need beats >= 1 and keys >= 2 * beats, got keys={keys}, beats={beats}")
    if area_change <= -1.0:
        raise ValueError(f"area_change must be > -1, got {area_change}")
    centre = _centroid(container.outer)

    def scaled(t: float, loop: np.ndarray) -> np.ndarray:
        area = 1.0 + area_change * (1.0 - np.cos(2.0 * np.pi * beats * t)) / 2.0
        return centre + (loop - centre) * np.sqrt(area)

    return _animated(container, np.arange(keys) / keys, scaled)


def _resample(ring: np.ndarray, n: int) -> np.ndarray:
    """n points evenly spaced by arc length along a closed ring (shapely's, last point repeated),
    starting from its point of largest x."""
    from shapely.geometry import LineString

    start = int(np.argmax(ring[:-1, 0]))
    line = LineString(np.vstack([ring[start:-1], ring[: start + 1]]))
    return np.array([line.interpolate(s, normalized=True).coords[0] for s in np.arange(n) / n])


def _big_fish_outline(n: int) -> np.ndarray:
    """A side view of a fish, nose at +x, forked tail at -x, about 2 units long, smooth: a body ellipse
    joined by a tail fan, the corners rounded off (an opening and a closing of the union)."""
    from shapely.geometry import Polygon

    body = Polygon(_ellipse(0.25, 0.0, 0.75, 0.42, 96))
    tail = Polygon([(-0.3, 0.14), (-1.0, 0.5), (-0.82, 0.0), (-1.0, -0.5), (-0.3, -0.14)])
    shape = body.union(tail).buffer(-0.06, quad_segs=16).buffer(0.12, quad_segs=16).buffer(-0.06, quad_segs=16)
    return _ccw(_resample(np.asarray(shape.exterior.coords), n))


def swimming_fish_container(
    size: float = 250.0,
    n: int = 100,
    keys: int = 16,
    swings: int = 1,
    swing_deg: float = 20.0,
    bob: float = 0.03,
    center=(0.0, 0.0),
) -> Container:
    """A large fish, about 2 * size long, whose tail swings from side to side `swings` times per loop
    while the whole fish bobs up and down once per loop, by bob * size.

    The tail bends about a joint behind the body's middle, each point by swing_deg times a weight
    that eases from 0 at the joint to 1 at the tail's tip (smoothstep), so the bend has no kink
    and the outline does not fold. `keys` keys, looping, at least 4 * swings (each swing's two
    extremes and the straight tail between them); n outline points."""
    if swings < 1 or keys < 4 * swings:
        raise ValueError(f"need swings >= 1 and keys >= 4 * swings, got keys={keys}, swings={swings}")
    rest = _big_fish_outline(n) * size
    joint, reach = -0.1 * size, 0.9 * size
    c = np.asarray(center, dtype=np.float64)

    def swum(t: float, loop: np.ndarray) -> np.ndarray:
        angle = np.radians(swing_deg * np.sin(2.0 * np.pi * swings * t))
        turn = angle * _smoothstep(joint - loop[:, 0], 0.0, reach)
        rel = loop - (joint, 0.0)
        bent = np.column_stack(
            [np.cos(turn) * rel[:, 0] - np.sin(turn) * rel[:, 1], np.sin(turn) * rel[:, 0] + np.cos(turn) * rel[:, 1]]
        ) + (joint, 0.0)
        return bent + c + (0.0, bob * size * np.sin(2.0 * np.pi * t))

    return _animated(Container(prim_path="", outer=rest), np.arange(keys) / keys, swum)
