"""The number and length syntax that attributes, transform lists and path data share."""

from __future__ import annotations

import math
import re
from types import MappingProxyType

NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
NUMBER_RE = re.compile(NUMBER)
WHITESPACE = " \t\r\n\f"
# CSS absolute units in px (96 per inch); font-relative units at the 16 px browser default.
_UNIT_PX = MappingProxyType(
    {
        "": 1.0,
        "px": 1.0,
        "in": 96.0,
        "cm": 96.0 / 2.54,
        "mm": 96.0 / 25.4,
        "q": 96.0 / 101.6,
        "pt": 96.0 / 72.0,
        "pc": 16.0,
        "em": 16.0,
        "rem": 16.0,
        "ex": 8.0,
    }
)
_LENGTH_RE = re.compile(rf"^\s*({NUMBER})\s*([A-Za-z]*|%)\s*$")


class ParseError(Exception):
    """Bad syntax at character offset `pos`; the caller names the file, element and attribute."""

    def __init__(self, msg: str, pos: int):
        super().__init__(msg)
        self.msg = msg
        self.pos = pos


def parse_length(text: str, axis: str, ref) -> float | None:
    """A length in user units, or None when it is not one.

    Percentages are of `ref` (the viewport's width, height), along `axis` "x", "y" or
    anything else for the normalised diagonal; with `ref` None they are not lengths.
    """
    m = _LENGTH_RE.match(text)
    if not m:
        return None
    value = float(m.group(1))
    unit = m.group(2).lower()
    if unit == "%":
        if ref is None:
            return None
        w, h = ref
        r = {"x": w, "y": h}.get(axis, math.hypot(w, h) / math.sqrt(2))
        return value / 100.0 * r
    if unit not in _UNIT_PX:
        return None
    return value * _UNIT_PX[unit]


def parse_numbers(text: str) -> list[float] | None:
    """A comma/whitespace separated list of numbers, or None if anything else is in it."""
    out = []
    i, n = 0, len(text)
    expect_number = False
    while True:
        while i < n and text[i] in WHITESPACE:
            i += 1
        if i >= n:
            break
        if text[i] == "," and out and not expect_number:
            i += 1
            expect_number = True
            continue
        m = NUMBER_RE.match(text, i)
        if not m:
            return None
        out.append(float(m.group()))
        i = m.end()
        expect_number = False
    if expect_number:
        return None
    return out
