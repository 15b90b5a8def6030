"""Affine maps as 3x3 matrices: `transform` lists, and viewBox with preserveAspectRatio."""

from __future__ import annotations

import math
import re
from types import MappingProxyType

import numpy as np

from .syntax import WHITESPACE, ParseError, parse_numbers

_TRANSFORM_NAME = re.compile(r"(matrix|translate|scale|rotate|skewX|skewY)\s*\(")
_TRANSFORM_ARITY = MappingProxyType(
    {"matrix": (6,), "translate": (1, 2), "scale": (1, 2), "rotate": (1, 3), "skewX": (1,), "skewY": (1,)}
)


def translate(tx, ty) -> np.ndarray:
    return np.array([[1.0, 0.0, tx], [0.0, 1.0, ty], [0.0, 0.0, 1.0]])


def viewbox_matrix(vb, w, h, par) -> np.ndarray:
    """The map from the viewBox `vb` (x, y, width, height) to a w x h viewport, under the
    preserveAspectRatio value `par` (None: xMidYMid meet)."""
    vx, vy, vw, vh = vb
    align, meet = "xMidYMid", True
    if par:
        words = par.split()
        if words and words[0] == "defer":
            words = words[1:]
        if words:
            align = words[0]
        if len(words) > 1:
            meet = words[1] != "slice"
    sx, sy = w / vw, h / vh
    if align == "none":
        tx, ty = -vx * sx, -vy * sy
    else:
        s = min(sx, sy) if meet else max(sx, sy)
        sx = sy = s
        tx, ty = -vx * s, -vy * s
        ax = align[1:4] if len(align) == 8 else "Mid"
        ay = align[5:8] if len(align) == 8 else "Mid"
        if ax == "Mid":
            tx += (w - vw * s) / 2
        elif ax == "Max":
            tx += w - vw * s
        if ay == "Mid":
            ty += (h - vh * s) / 2
        elif ay == "Max":
            ty += h - vh * s
    return np.array([[sx, 0.0, tx], [0.0, sy, ty], [0.0, 0.0, 1.0]])


def parse_transform(text: str) -> np.ndarray:
    """A `transform` attribute's list (matrix, translate, scale, rotate, skewX, skewY) as one matrix.

    Raises `ParseError` at the offset of the first bad function."""
    m_total = np.eye(3)
    i, n = 0, len(text)
    first = True
    while True:
        while i < n and text[i] in WHITESPACE:
            i += 1
        if i < n and text[i] == "," and not first:
            i += 1
            while i < n and text[i] in WHITESPACE:
                i += 1
        if i >= n:
            break
        m = _TRANSFORM_NAME.match(text, i)
        if not m:
            raise ParseError("expected matrix, translate, scale, rotate, skewX or skewY", i)
        name = m.group(1)
        close = text.find(")", m.end())
        if close < 0:
            raise ParseError("missing ')'", m.end())
        args = parse_numbers(text[m.end() : close])
        if args is None:
            raise ParseError(f"bad numbers in {name}()", m.end())
        if not all(math.isfinite(v) for v in args):  # 1e400 reads as inf; cos(inf) raises
            raise ParseError(f"a number in {name}() is out of range", m.end())
        if len(args) not in _TRANSFORM_ARITY[name]:
            raise ParseError(
                f"{name}() takes {' or '.join(map(str, _TRANSFORM_ARITY[name]))} numbers, not {len(args)}", m.end()
            )
        m_total = m_total @ _transform_function(name, args)
        i = close + 1
        first = False
    return m_total


def _transform_function(name: str, args: list[float]) -> np.ndarray:
    if name == "matrix":
        a, b, c, d, e, f = args
        return np.array([[a, c, e], [b, d, f], [0.0, 0.0, 1.0]])
    if name == "translate":
        return translate(args[0], args[1] if len(args) > 1 else 0.0)
    if name == "scale":
        sx = args[0]
        sy = args[1] if len(args) > 1 else sx
        return np.diag([sx, sy, 1.0])
    if name == "rotate":
        a = math.radians(args[0])
        ca, sa = math.cos(a), math.sin(a)
        t = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
        if len(args) == 3:
            t = translate(args[1], args[2]) @ t @ translate(-args[1], -args[2])
        return t
    if name == "skewX":
        return np.array([[1.0, math.tan(math.radians(args[0])), 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    return np.array([[1.0, 0.0, 0.0], [math.tan(math.radians(args[0])), 1.0, 0.0], [0.0, 0.0, 1.0]])
