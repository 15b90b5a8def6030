"""Each element's computed fill: presentation attributes, `<style>` rules and `style=""`, inherited.

The properties read are fill, fill-rule (nonzero, evenodd), color (for currentColor), display
and visibility; presentation attributes come first, then stylesheet rules in specificity
order, then the style attribute, so the later wins. Stylesheets are the small subset SVG
exporters write: rules whose selectors are a tag, `.class`es and an `#id`, or `*`; other
selectors and at-rules are skipped. A gradient paint gives the average of its stop colours
(in linear RGB), an unresolvable `url(#...)` its fallback or black. Strokes and opacity are
not read: only the filled geometry counts.
"""

from __future__ import annotations

import re

import numpy as np

from .colour import linear_to_srgb, parse_color, srgb_to_linear
from .document import href_id, split_tag, svg_tag

_PRESENTATION_ATTRIBUTES = ("fill", "fill-rule", "color", "display", "visibility")
_SIMPLE_SELECTOR = re.compile(r"^(\*|[A-Za-z][\w-]*)?((?:[.#][\w-]+)*)$")
_BLACK = (0.0, 0.0, 0.0)
_MAX_GRADIENT_HREFS = 16


def initial_style() -> dict:
    """The root's inherited properties before any declaration."""
    return {"fill": _BLACK, "fill-rule": "nonzero", "color": _BLACK, "visibility": "visible"}


class StyleSheet:
    """The document's `<style>` rules, and the paint servers its `url(#id)` fills can name."""

    def __init__(self, root, ids: dict[str, object]):
        self.ids = ids
        self.rules: list = []  # (specificity, order, selector, declarations)
        texts = [
            "".join(el.itertext())
            for el in root.iter()
            if svg_tag(el) == "style" and el.get("type") in (None, "", "text/css")
        ]
        for text in texts:
            for selectors, decls in _parse_stylesheet(text):
                for sel in selectors:
                    parsed = _parse_selector(sel)
                    if parsed is not None:
                        self.rules.append((parsed[0], len(self.rules), parsed[1], decls))
        self.rules.sort(key=lambda r: (r[0], r[1]))

    def computed(self, el, parent: dict) -> dict:
        """The element's properties, given its parent's computed ones (display is not inherited)."""
        st = dict(parent)
        st.pop("display", None)
        declared: list[tuple[str, str]] = []
        for name in _PRESENTATION_ATTRIBUTES:
            v = el.get(name)
            if v is not None:
                declared.append((name, v))
        for _, _, sel, decls in self.rules:
            if _selector_matches(sel, el):
                declared.extend(decls)
        style = el.get("style")
        if style:
            declared.extend(_parse_declarations(style))
        # currentColor needs the element's own color, so resolve color first.
        for name, value in declared:
            if name == "color":
                self._set_property(st, parent, name, value)
        for name, value in declared:
            if name != "color":
                self._set_property(st, parent, name, value)
        return st

    def _set_property(self, st, parent, name, value):
        value = value.strip()
        if value.lower().endswith("!important"):
            value = value[: -len("!important")].strip()
        if value == "inherit":
            if name in parent:
                st[name] = parent[name]
            return
        if name == "fill":
            paint = self._paint(value, st.get("color", _BLACK))
            if paint is not None:
                st["fill"] = paint
        elif name == "color":
            c = parse_color(value, parent.get("color", _BLACK))
            if c is not None and c != "none":
                st["color"] = c
        elif name == "fill-rule":
            if value in ("nonzero", "evenodd"):
                st["fill-rule"] = value
        elif name == "display":
            st["display"] = value
        elif name == "visibility":
            if value in ("visible", "hidden", "collapse"):
                st["visibility"] = value

    def _paint(self, value: str, current):
        """A colour tuple, "none", or None for an invalid value (the declaration is ignored)."""
        m = re.match(r"url\(\s*['\"]?#([^)'\"]+)['\"]?\s*\)\s*(.*)$", value)
        if m:
            fallback = m.group(2).strip()
            target = self.ids.get(m.group(1))
            if target is not None:
                c = self._gradient_color(target, current)
                if c is not None:
                    return c
            if fallback:
                return parse_color(fallback, current)
            return _BLACK  # unresolvable paint server: keep the shape, default colour
        return parse_color(value, current)

    def _gradient_color(self, el, current, depth=0):
        tag = split_tag(el.tag)[1]
        if tag not in ("linearGradient", "radialGradient") or depth > _MAX_GRADIENT_HREFS:
            return None
        stops = [s for s in el if split_tag(s.tag)[1] == "stop"]
        if not stops:
            href = href_id(el)
            if href and href in self.ids:
                return self._gradient_color(self.ids[href], current, depth + 1)
            return None
        acc = np.zeros(3)
        count = 0
        for s in stops:
            value = s.get("stop-color")
            for n, v in _parse_declarations(s.get("style") or ""):
                if n == "stop-color":
                    value = v
            c = parse_color((value or "black").strip(), current)
            if isinstance(c, tuple):
                acc += srgb_to_linear(np.array(c))
                count += 1
        if not count:
            return None
        return tuple(float(v) for v in linear_to_srgb(acc / count))


def _parse_declarations(text: str) -> list[tuple[str, str]]:
    """`name: value; ...` as (lower-case name, value) pairs."""
    out = []
    for part in text.split(";"):
        name, sep, value = part.partition(":")
        if sep:
            out.append((name.strip().lower(), value.strip()))
    return out


def _parse_stylesheet(text: str):
    """(selectors, declarations) of every rule outside at-rules."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = text.replace("<![CDATA[", "").replace("]]>", "")
    i, n = 0, len(text)
    while i < n:
        j = text.find("{", i)
        if j < 0:
            return
        prelude = text[i:j].strip()
        # Find the matching closing brace (at-rules such as @media nest blocks).
        depth, k = 1, j + 1
        while k < n and depth:
            if text[k] == "{":
                depth += 1
            elif text[k] == "}":
                depth -= 1
            k += 1
        body = text[j + 1 : k - 1]
        i = k
        # Statements like `@import ...;` before the block belong to the prelude; drop them.
        prelude = prelude.split(";")[-1].strip()
        if prelude.startswith("@") or not prelude:
            continue
        yield [s.strip() for s in prelude.split(",") if s.strip()], _parse_declarations(body)


def _parse_selector(sel: str):
    """((ids, classes, tags), (tag or None, id or None, classes)) or None when unsupported."""
    m = _SIMPLE_SELECTOR.match(sel)
    if not m or not sel:
        return None
    tag = m.group(1)
    rest = re.findall(r"([.#])([\w-]+)", m.group(2))
    ids = [v for k, v in rest if k == "#"]
    classes = [v for k, v in rest if k == "."]
    if len(ids) > 1:
        return None
    spec = (len(ids), len(classes), 1 if tag and tag != "*" else 0)
    return spec, (None if tag in (None, "*") else tag, ids[0] if ids else None, classes)


def _selector_matches(sel, el) -> bool:
    tag, eid, classes = sel
    if tag is not None and split_tag(el.tag)[1] != tag:
        return False
    if eid is not None and el.get("id") != eid:
        return False
    if classes:
        have = set((el.get("class") or "").split())
        if not all(c in have for c in classes):
            return False
    return True
