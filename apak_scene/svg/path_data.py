"""Outline geometry in an element's own coordinates: path data, and the basic shapes as paths.

Path data: all commands (M L H V C S Q T A Z, absolute and relative, implicit repeats, packed
numbers such as "1.5.5" and arc flags such as "a1 1 0 011 1"). Arcs go through the
endpoint-to-centre conversion of the SVG implementation notes, out-of-range radii scaled up.
Basic shapes: `rect` (rounded by rx/ry), `circle`, `ellipse`, `polygon` and `polyline`
(closed, as SVG fills them).

A subpath is a start point and segments, each one of
("L", end), ("Q", control, end), ("C", control1, control2, end) or
("A", cx, cy, rx, ry, phi, theta1, dtheta, end), an elliptical arc in centre form (phi and
the angles in radians).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType

from .syntax import NUMBER_RE, WHITESPACE, ParseError

_ARITY = MappingProxyType({"m": 2, "l": 2, "h": 1, "v": 1, "c": 6, "s": 4, "q": 4, "t": 2, "a": 7, "z": 0})


@dataclass
class Subpath:
    start: tuple
    segments: list = field(default_factory=list)  # see the module docstring


def tokenize_path(d: str) -> list[tuple[str, list[float], int]]:
    """(command letter, arguments, offset) for every command, implicit repeats made explicit."""
    out = []
    i, n = 0, len(d)

    def skip_wsp(j):
        while j < n and d[j] in WHITESPACE:
            j += 1
        return j

    def number(j):
        m = NUMBER_RE.match(d, j)
        if not m:
            raise ParseError("expected a number", j)
        return float(m.group()), m.end()

    def arguments(cmd, j):
        args = []
        for k in range(_ARITY[cmd.lower()]):
            if k:
                j = skip_wsp(j)
                if j < n and d[j] == ",":
                    j = skip_wsp(j + 1)
            if cmd in "Aa" and k in (3, 4):
                if j < n and d[j] in "01":
                    args.append(float(d[j]))
                    j += 1
                else:
                    raise ParseError("expected an arc flag (0 or 1)", j)
            else:
                v, j = number(j)
                args.append(v)
        return args, j

    i = skip_wsp(i)
    if i >= n:
        return out
    if d[i] not in "Mm":
        raise ParseError("path data must begin with a moveto (M or m)", i)
    while True:
        i = skip_wsp(i)
        if i >= n:
            break
        c = d[i]
        if c.lower() not in _ARITY or not c.isalpha():
            if c in "+-.0123456789," and out and out[-1][0] in "Zz":
                raise ParseError("numbers after a closepath need a command letter", i)
            raise ParseError(f"unexpected character {c!r}", i)
        start = i
        i = skip_wsp(i + 1)
        if c in "Zz":
            out.append((c, [], start))
            continue
        args, i = arguments(c, i)
        out.append((c, args, start))
        repeat = {"M": "L", "m": "l"}.get(c, c)
        while True:
            j = skip_wsp(i)
            comma = j < n and d[j] == ","
            if comma:
                j = skip_wsp(j + 1)
            if j < n and (d[j] in "+-.0123456789"):
                args, i = arguments(repeat, j)
                out.append((repeat, args, j))
            elif comma:
                raise ParseError("expected a number after ','", j)
            else:
                i = j
                break
    return out


def parse_path_data(d: str) -> list[Subpath]:
    """The subpaths of a `d` attribute, in absolute coordinates; raises `ParseError` at the first bad character."""
    subpaths: list[Subpath] = []
    cur = (0.0, 0.0)
    start = (0.0, 0.0)
    sp: Subpath | None = None
    last_cmd = ""
    last_ctrl = None  # second control point of the previous cubic, or the control of the previous quadratic
    for cmd, a, _ in tokenize_path(d):
        rel = cmd.islower()
        up = cmd.upper()
        ox, oy = cur if rel else (0.0, 0.0)
        if up == "M":
            cur = (ox + a[0], oy + a[1])
            start = cur
            sp = Subpath(start=cur)
            subpaths.append(sp)
            last_cmd, last_ctrl = up, None
            continue
        if up == "Z":
            cur = start
            sp = None  # a drawing command after Z starts a new subpath at `start`
            last_cmd, last_ctrl = up, None
            continue
        if sp is None:
            sp = Subpath(start=start)
            subpaths.append(sp)
        if up == "L":
            end = (ox + a[0], oy + a[1])
            sp.segments.append(("L", end))
            ctrl = None
        elif up == "H":
            end = (ox + a[0], cur[1])
            sp.segments.append(("L", end))
            ctrl = None
        elif up == "V":
            end = (cur[0], oy + a[0])
            sp.segments.append(("L", end))
            ctrl = None
        elif up == "C":
            c1 = (ox + a[0], oy + a[1])
            ctrl = (ox + a[2], oy + a[3])
            end = (ox + a[4], oy + a[5])
            sp.segments.append(("C", c1, ctrl, end))
        elif up == "S":
            c1 = (2 * cur[0] - last_ctrl[0], 2 * cur[1] - last_ctrl[1]) if last_cmd in ("C", "S") else cur
            ctrl = (ox + a[0], oy + a[1])
            end = (ox + a[2], oy + a[3])
            sp.segments.append(("C", c1, ctrl, end))
        elif up == "Q":
            ctrl = (ox + a[0], oy + a[1])
            end = (ox + a[2], oy + a[3])
            sp.segments.append(("Q", ctrl, end))
        elif up == "T":
            ctrl = (2 * cur[0] - last_ctrl[0], 2 * cur[1] - last_ctrl[1]) if last_cmd in ("Q", "T") else cur
            end = (ox + a[0], oy + a[1])
            sp.segments.append(("Q", ctrl, end))
        else:  # A
            end = (ox + a[5], oy + a[6])
            seg = _arc_segment(cur, a[0], a[1], a[2], a[3] != 0.0, a[4] != 0.0, end)
            if seg is not None:
                sp.segments.append(seg)
            ctrl = None
        cur = end
        last_cmd, last_ctrl = up, ctrl
    return subpaths


def _arc_segment(p0, rx, ry, phi_deg, large, sweep, p1):
    """An arc in centre parameterisation (SVG implementation notes, B.2.4 and B.2.5)."""
    if p0 == p1:
        return None  # an arc to the current point is omitted
    rx, ry = abs(rx), abs(ry)
    if rx == 0.0 or ry == 0.0:
        return ("L", p1)
    if not all(math.isfinite(v) for v in (rx, ry, phi_deg, *p0, *p1)):
        return ("L", p1)  # non-finite end points are refused after the transform
    seg = _arc_centre(p0, rx, ry, phi_deg, large, sweep, p1)
    if seg is None or not all(math.isfinite(v) for v in seg[1:8]):
        # Radii so far apart in magnitude that the centre cannot be computed in floating
        # point: the arc is flat at that scale, a straight line is the best answer.
        return ("L", p1)
    return seg


def _arc_centre(p0, rx, ry, phi_deg, large, sweep, p1):
    # Products rather than ** 2: float ** raises OverflowError where * gives inf.
    phi = math.radians(phi_deg % 360.0)
    cphi, sphi = math.cos(phi), math.sin(phi)
    dx2 = (p0[0] - p1[0]) / 2.0
    dy2 = (p0[1] - p1[1]) / 2.0
    x1p = cphi * dx2 + sphi * dy2
    y1p = -sphi * dx2 + cphi * dy2
    qx, qy = x1p / rx, y1p / ry
    lam = qx * qx + qy * qy
    if lam > 1.0:  # radii too small to reach the end point: scale them up just enough
        s = math.sqrt(lam)
        rx *= s
        ry *= s
    rxry, rxy, ryx = rx * ry, rx * y1p, ry * x1p
    num = rxry * rxry - rxy * rxy - ryx * ryx
    den = rxy * rxy + ryx * ryx
    if den == 0.0:
        return None
    ratio = num / den
    coef = math.sqrt(ratio) if ratio > 0.0 else 0.0  # also for a nan ratio
    if large == sweep:
        coef = -coef
    cxp = coef * rx * y1p / ry
    cyp = -coef * ry * x1p / rx
    cx = cphi * cxp - sphi * cyp + (p0[0] + p1[0]) / 2.0
    cy = sphi * cxp + cphi * cyp + (p0[1] + p1[1]) / 2.0
    ux, uy = (x1p - cxp) / rx, (y1p - cyp) / ry
    vx, vy = (-x1p - cxp) / rx, (-y1p - cyp) / ry
    th1 = math.atan2(uy, ux)
    dth = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
    if not sweep and dth > 0:
        dth -= 2 * math.pi
    elif sweep and dth < 0:
        dth += 2 * math.pi
    return ("A", cx, cy, rx, ry, phi, th1, dth, p1)


def rect_subpaths(x, y, w, h, rx, ry) -> list[Subpath]:
    """A w x h rectangle (both positive), its corners rounded by rx, ry (None or negative: auto)."""
    if rx is not None and rx < 0:
        rx = None
    if ry is not None and ry < 0:
        ry = None
    if rx is None:
        rx = ry
    if ry is None:
        ry = rx
    rx = min(rx or 0.0, w / 2)
    ry = min(ry or 0.0, h / 2)
    if rx <= 0 or ry <= 0:
        return [Subpath(start=(x, y), segments=[("L", (x + w, y)), ("L", (x + w, y + h)), ("L", (x, y + h))])]
    hp = math.pi / 2
    segs = [
        ("L", (x + w - rx, y)),
        ("A", x + w - rx, y + ry, rx, ry, 0.0, -hp, hp, (x + w, y + ry)),
        ("L", (x + w, y + h - ry)),
        ("A", x + w - rx, y + h - ry, rx, ry, 0.0, 0.0, hp, (x + w - rx, y + h)),
        ("L", (x + rx, y + h)),
        ("A", x + rx, y + h - ry, rx, ry, 0.0, hp, hp, (x, y + h - ry)),
        ("L", (x, y + ry)),
        ("A", x + rx, y + ry, rx, ry, 0.0, math.pi, hp, (x + rx, y)),
    ]
    return [Subpath(start=(x + rx, y), segments=segs)]


def ellipse_subpaths(cx, cy, rx, ry) -> list[Subpath]:
    """An ellipse (a circle when rx == ry) as one full-turn arc; none unless both radii are positive."""
    if not (rx > 0 and ry > 0):
        return []
    return [Subpath(start=(cx + rx, cy), segments=[("A", cx, cy, rx, ry, 0.0, 0.0, 2 * math.pi, (cx + rx, cy))])]


def polyline_subpaths(coordinates: list[float]) -> list[Subpath]:
    """A polygon or polyline from its flat x, y list; none below three points (no area to fill)."""
    if len(coordinates) < 6:
        return []
    pts = [(coordinates[i], coordinates[i + 1]) for i in range(0, len(coordinates), 2)]
    return [Subpath(start=pts[0], segments=[("L", p) for p in pts[1:]])]
