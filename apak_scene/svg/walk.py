"""The document tree walked to its filled shapes, each with its transform and computed fill.

Shapes are `path`, `rect`, `circle`, `ellipse`, `polygon` and `polyline`; `line` has no fill
area and is skipped. Groups are `g`, `a`, nested `svg` (x, y, viewBox), `switch` (its first
renderable child) and `use` (href to any element with an id, `symbol` included). Content of
`defs`, `clipPath`, `mask`, `symbol`, `marker`, `pattern` is drawn only through `use`. Other
elements (text, image, ...) are ignored, and so are clip paths and masks. `transform` lists
apply on every element; the root viewBox maps with preserveAspectRatio (default xMidYMid
meet). `fill="none"` (or `transparent`), `display: none` and hidden visibility leave a shape out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from .colour import srgb_to_linear
from .document import element_ids, href_id, split_tag, svg_tag
from .path_data import ellipse_subpaths, parse_path_data, polyline_subpaths, rect_subpaths
from .style import StyleSheet, initial_style
from .syntax import ParseError, parse_length, parse_numbers
from .transform import parse_transform, translate, viewbox_matrix

_MAX_SHAPES = 100_000  # guards against exponential <use> expansion
_MAX_USE_DEPTH = 32
_MAX_NESTING = 150  # element nesting depth the tree walk follows (Python's recursion limit is ~1000 frames)

_CONTAINERS = frozenset({"g", "a"})
_SHAPES = frozenset({"path", "rect", "circle", "ellipse", "polygon", "polyline", "line"})
# Drawn only when referenced by <use> (or not at all).
_NOT_RENDERED = frozenset(
    {
        "defs",
        "clipPath",
        "mask",
        "symbol",
        "marker",
        "pattern",
        "linearGradient",
        "radialGradient",
        "style",
        "script",
        "title",
        "desc",
        "metadata",
        "filter",
        "font",
        "font-face",
        "foreignObject",
        "text",
        "image",
        "cursor",
        "view",
        "animate",
        "animateTransform",
        "animateMotion",
        "set",
    }
)


@dataclass
class Shape:
    tag: str
    elem_id: str
    attribute: str  # the geometry attribute named in errors
    subpaths: list  # list of Subpath, local coordinates
    ctm: np.ndarray  # 3x3, local -> root viewport (y down)
    color: tuple  # linear RGB
    fill_rule: str


def filled_shapes(path: str, root) -> tuple[list[Shape], float | None]:
    """The drawing's filled shapes in document order, and the root viewport's height (None
    when the file gives no viewport size)."""
    walk = _Walk(path, root)
    walk.check_expansion(root)
    _, vp_h, root_m = walk.root_viewport(root)
    walk.walk_children(root, root_m, walk.styles.computed(root, initial_style()), depth=0, use_stack=())
    return walk.shapes, vp_h


class _Walk:
    def __init__(self, path: str, root):
        self.path = path
        self.ids = element_ids(root)
        self.styles = StyleSheet(root, self.ids)
        self.shapes: list[Shape] = []
        self.level = 0  # nesting depth of the walk
        self.vb_size = (100.0, 100.0)  # for percentage lengths

    def check_expansion(self, root) -> None:
        """Refuse a drawing whose <use> references would expand to more than _MAX_SHAPES shapes.

        The count is an upper bound (shapes whatever their fill), computed once per element,
        so that a "billion laughs" of nested <use> is refused at once instead of after
        drawing _MAX_SHAPES shapes one by one. Circular references are left to the walk,
        which names them."""
        memo: dict[int, int] = {}
        active: set[int] = set()
        cap = _MAX_SHAPES + 1

        def count(el) -> int:
            key = id(el)
            if key in memo:
                return memo[key]
            if key in active:
                return 0
            active.add(key)
            tag = svg_tag(el)
            n = 0
            if tag is None or (tag in _NOT_RENDERED and tag != "symbol"):
                n = 0
            elif tag in _SHAPES:
                n = 1
            elif tag == "use":
                target = self.ids.get(href_id(el))
                n = count(target) if target is not None else 0
            else:
                for child in el:
                    n = min(cap, n + count(child))
            active.discard(key)
            memo[key] = n
            return n

        try:
            # Descendants before ancestors (reversed document order), so the recursion
            # only follows <use> chains, never the depth of the tree.
            for el in reversed(list(root.iter())):
                count(el)
        except RecursionError:
            return  # a <use> chain this long is refused by the walk, with a message
        if count(root) >= cap:
            raise self.error(f"more than {_MAX_SHAPES} shapes once <use> references are expanded", root)

    # -- errors
    def error(self, message: str, el=None, attribute: str = "") -> SceneError:
        prim = ""
        if el is not None:
            prim = el.get("id") or split_tag(el.tag)[1]
        return SceneError(message, file=self.path, prim=prim, attribute=attribute)

    # -- viewport
    def root_viewport(self, root):
        vb = self._viewbox(root)
        w = self._length_attr(root, "width", None, percent_ok=False)
        h = self._length_attr(root, "height", None, percent_ok=False)
        if vb is not None:
            vx, vy, vw, vh = vb
            self.vb_size = (vw, vh)
            if w is None and h is None:
                w, h = vw, vh
            elif w is None:
                w = h * vw / vh
            elif h is None:
                h = w * vh / vw
            m = viewbox_matrix(vb, w, h, root.get("preserveAspectRatio"))
        else:
            m = np.eye(3)
            if w is not None and h is not None:
                self.vb_size = (w, h)
        if w is not None and h is not None and (w <= 0 or h <= 0):
            raise self.error("the SVG's width and height must be positive", root, "width")
        return w, h, m

    def _viewbox(self, el):
        text = el.get("viewBox")
        if text is None:
            return None
        nums = parse_numbers(text)
        if nums is None or len(nums) != 4:
            raise self.error(f"viewBox must be four numbers, not {text!r}", el, "viewBox")
        if not (nums[2] > 0 and nums[3] > 0) or not all(math.isfinite(v) for v in nums):
            raise self.error(f"viewBox width and height must be positive, not {text!r}", el, "viewBox")
        return tuple(nums)

    def _length_attr(self, el, name, default, axis="x", percent_ok=True):
        text = el.get(name)
        if text is None or text.strip() in ("", "auto"):
            return default
        value = parse_length(text, axis, self.vb_size if percent_ok else None)
        if value is None:
            if not percent_ok and text.strip().endswith("%"):
                return default
            raise self.error(f"bad length {text!r}", el, name)
        return value

    # -- walk
    def walk_children(self, el, ctm, style, depth, use_stack):
        for child in el:
            self.walk(child, ctm, style, depth, use_stack)

    def walk(self, el, ctm, parent_style, depth, use_stack, via_use=False):
        self.level += 1
        try:
            if self.level > _MAX_NESTING:
                raise self.error(f"elements nested more than {_MAX_NESTING} deep", el)
            self._walk(el, ctm, parent_style, depth, use_stack, via_use)
        finally:
            self.level -= 1

    def _walk(self, el, ctm, parent_style, depth, use_stack, via_use=False):
        tag = svg_tag(el)
        if tag is None:
            return
        if tag in _NOT_RENDERED and not (via_use and tag == "symbol"):
            return
        if tag not in _CONTAINERS and tag not in _SHAPES and tag not in ("svg", "use", "switch", "symbol"):
            return
        st = self.styles.computed(el, parent_style)
        if st.get("display", "inline").strip() == "none":
            return
        m = ctm @ self._transform(el)
        if tag in _CONTAINERS:
            self.walk_children(el, m, st, depth, use_stack)
        elif tag == "switch":
            for child in el:
                ctag = svg_tag(child)
                if ctag in _CONTAINERS or ctag in _SHAPES or ctag in ("svg", "use"):
                    self.walk(child, m, st, depth, use_stack)
                    break
        elif tag in ("svg", "symbol"):
            self._walk_viewport(el, m, st, depth, use_stack)
        elif tag == "use":
            self._walk_use(el, m, st, depth, use_stack)
        else:
            self._shape(el, tag, m, st)

    def _walk_viewport(self, el, m, st, depth, use_stack, width=None, height=None):
        x = self._length_attr(el, "x", 0.0, "x")
        y = self._length_attr(el, "y", 0.0, "y")
        w = width if width is not None else self._length_attr(el, "width", None, "x")
        h = height if height is not None else self._length_attr(el, "height", None, "y")
        vb = self._viewbox(el)
        m = m @ translate(x, y)
        if vb is not None:
            if w is None:
                w = vb[2]
            if h is None:
                h = vb[3]
            if w <= 0 or h <= 0:
                return
            m = m @ viewbox_matrix(vb, w, h, el.get("preserveAspectRatio"))
        self.walk_children(el, m, st, depth, use_stack)

    def _walk_use(self, el, m, st, depth, use_stack):
        href = href_id(el)
        if not href:
            return
        target = self.ids.get(href)
        if target is None:
            return  # a missing reference draws nothing
        if target in use_stack or depth >= _MAX_USE_DEPTH:
            raise self.error(f"<use> reference to #{href} is circular or nested too deeply", el, "href")
        x = self._length_attr(el, "x", 0.0, "x")
        y = self._length_attr(el, "y", 0.0, "y")
        m = m @ translate(x, y)
        stack = use_stack + (target,)
        if split_tag(target.tag)[1] == "symbol":
            w = self._length_attr(el, "width", None, "x")
            h = self._length_attr(el, "height", None, "y")
            st2 = self.styles.computed(target, st)
            if st2.get("display", "inline").strip() == "none":
                return
            self._walk_viewport(target, m @ self._transform(target), st2, depth + 1, stack, w, h)
        else:
            self.walk(target, m, st, depth + 1, stack, via_use=True)

    def _transform(self, el) -> np.ndarray:
        text = el.get("transform")
        if not text:
            return np.eye(3)
        try:
            return parse_transform(text)
        except ParseError as e:
            raise self.error(f"bad transform at offset {e.pos}: {e.msg} (in {text!r})", el, "transform") from None

    # -- shapes
    def _shape(self, el, tag, m, st):
        fill = st.get("fill")
        if fill is None or fill == "none" or st.get("visibility") in ("hidden", "collapse"):
            return
        if tag == "line":
            return
        if len(self.shapes) >= _MAX_SHAPES:
            raise self.error(f"more than {_MAX_SHAPES} shapes (runaway <use> expansion?)", el)
        attr, subpaths = self._geometry(el, tag)
        if not subpaths:
            return
        self.shapes.append(
            Shape(
                tag=tag,
                elem_id=el.get("id") or "",
                attribute=attr,
                subpaths=subpaths,
                ctm=m,
                color=tuple(float(v) for v in srgb_to_linear(np.array(fill, dtype=np.float64))),
                fill_rule=st.get("fill-rule", "nonzero"),
            )
        )

    def _geometry(self, el, tag):
        """(the attribute errors name, the subpaths) of a shape element."""
        if tag == "path":
            d = el.get("d")
            if d is None:
                return "d", []
            try:
                return "d", parse_path_data(d)
            except ParseError as e:
                near = d[max(0, e.pos - 10) : e.pos + 10]
                raise self.error(f"bad path data at offset {e.pos}: {e.msg} (near {near!r})", el, "d") from None
        if tag == "rect":
            return "width", self._rect(el)
        if tag == "circle":
            cx = self._length_attr(el, "cx", 0.0, "x")
            cy = self._length_attr(el, "cy", 0.0, "y")
            r = self._length_attr(el, "r", 0.0, "xy")
            return "r", ellipse_subpaths(cx, cy, r, r)
        if tag == "ellipse":
            cx = self._length_attr(el, "cx", 0.0, "x")
            cy = self._length_attr(el, "cy", 0.0, "y")
            rx = self._length_attr(el, "rx", None, "x")
            ry = self._length_attr(el, "ry", None, "y")
            rx = ry if rx is None else rx
            ry = rx if ry is None else ry
            return "rx", ellipse_subpaths(cx, cy, rx or 0.0, ry or 0.0)
        # polygon, polyline
        nums = parse_numbers(el.get("points") or "")
        if nums is None or len(nums) % 2:
            raise self.error("points must be an even count of numbers", el, "points")
        return "points", polyline_subpaths(nums)

    def _rect(self, el):
        x = self._length_attr(el, "x", 0.0, "x")
        y = self._length_attr(el, "y", 0.0, "y")
        w = self._length_attr(el, "width", 0.0, "x")
        h = self._length_attr(el, "height", 0.0, "y")
        if not (w > 0 and h > 0):
            return []
        rx = self._length_attr(el, "rx", None, "x")
        ry = self._length_attr(el, "ry", None, "y")
        return rect_subpaths(x, y, w, h, rx, ry)
