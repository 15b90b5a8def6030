"""The layer tree walked to its fills: which shapes each fill paints, through which transforms.

Following the specification's shape rendering model: a fill paints every shape before it in its
group, nested groups' shapes included; a group's transform (`tr`) applies to everything in it;
a layer's transform (`ks`) applies to its shapes, then its parent's (`parent` names another
layer's `ind`), and a precomposition layer's to the layers of the precomposition it shows. Shapes
render in reverse order, so in file order (depth first) the fills run from the top one down.

A layer's properties run on its own clock: its containing composition's frame less its start
time `st`, divided by its stretch `sr`; a precomposition's layers on the clock of the layer that
shows it. A layer must be visible for the whole animation (its `ip`..`op` covering the file's).

What this cannot map is refused, naming the file, the layer (and shape) and the feature: masks,
track mattes, trim paths and the other shape modifiers, expressions, text and image layers,
precompositions with time remapping, skew, auto-orient and 3D layers. Strokes are not filled
area and are left out (as SVG import leaves them); a gradient fill paints the mean colour of its
stops; a fill with no opacity paints nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SceneError
from .properties import Property, PropertyError

FLATTEN_HINT = "; apak import-lottie --flatten bakes what a player renders instead"
MODIFIERS = {
    "rp": "repeaters",
    "rd": "rounded-corner modifiers",
    "pb": "pucker/bloat modifiers",
    "mm": "merge paths",
    "tw": "twist modifiers",
    "op": "offset paths",
    "zz": "zig-zag modifiers",
}
IGNORED_STYLES = {"st", "gs", "tr"}  # strokes are not filled area; transforms are read with their group
SHAPES = {"sh", "rc", "el", "sr"}
_MAX_DEPTH = 64  # nested groups and precompositions


@dataclass(frozen=True)
class Clock:
    """A layer's frame from the file's frame: scale * frame + offset."""

    scale: float = 1.0
    offset: float = 0.0

    def local(self, frames: np.ndarray) -> np.ndarray:
        return self.scale * np.asarray(frames) + self.offset

    def file_frames(self, local: np.ndarray) -> np.ndarray:
        return (np.asarray(local) - self.offset) / self.scale

    def child(self, start: float, stretch: float) -> Clock:
        return Clock(self.scale / stretch, (self.offset - start) / stretch)


@dataclass(eq=False)
class TransformNode:
    """A layer's or a group's transform; one object per transform, so shapes that share it can tell."""

    clock: Clock
    anchor: Property
    position: list[Property]  # one 2-vector, or x and y apart
    scale: Property
    rotation: Property

    def matrices(self, frames: np.ndarray) -> np.ndarray:
        """(S, 3, 3) maps of the content to its parent's coordinates (y down, as Lottie's):
        translate by -anchor, scale, rotate clockwise on screen, translate by the position."""
        f = self.clock.local(frames)
        a = self.anchor.at(f)
        p = (
            self.position[0].at(f)
            if len(self.position) == 1
            else np.column_stack([q.at(f)[:, 0] for q in self.position])
        )
        s = self.scale.at(f) / 100.0
        r = np.radians(self.rotation.at(f)[:, 0])
        cos, sin = np.cos(r), np.sin(r)
        m = np.zeros((len(f), 3, 3))
        m[:, 0, 0], m[:, 0, 1] = cos * s[:, 0], -sin * s[:, 1]
        m[:, 1, 0], m[:, 1, 1] = sin * s[:, 0], cos * s[:, 1]
        m[:, :2, 2] = p[:, :2] - np.einsum("sij,sj->si", m[:, :2, :2], a[:, :2])
        m[:, 2, 2] = 1.0
        return m


@dataclass
class ShapeItem:
    """One shape (path, rectangle, ellipse or polystar) with the transforms above it, innermost first."""

    item: dict
    chain: list[TransformNode]
    clock: Clock
    where: str


@dataclass
class Paint:
    """One fill and the shapes it paints."""

    name: str
    where: str
    layer: str
    color: np.ndarray  # (3,) sRGB in [0, 1]
    rule: str  # "nonzero" | "evenodd"
    shapes: list[ShapeItem] = field(default_factory=list)

    def names(self) -> set[str]:
        """What --container-layer may call it: its layer's, its fill's or one of its shapes' name."""
        return {self.layer, self.name, *(s.item.get("nm", "") for s in self.shapes)} - {""}


class Walker:
    def __init__(self, path: str, doc: dict):
        self.path = path
        self.doc = doc
        self.assets = {a.get("id"): a for a in doc.get("assets", []) if isinstance(a, dict)}
        self.ip, self.op = float(doc["ip"]), float(doc["op"])
        self.paints: list[Paint] = []
        self.properties: list[tuple[Property, Clock]] = []

    def error(self, where: str, message: str) -> SceneError:
        return SceneError(message, file=self.path, prim=where)

    def refuse(self, where: str, feature: str) -> SceneError:
        return self.error(where, f"{feature} are not supported{FLATTEN_HINT}")

    def walk(self) -> list[Paint]:
        self._composition(self.doc["layers"], Clock(), [], "", 0)
        return self.paints

    def _property(self, prop, dims: int, default, where: str, what: str, clock: Clock) -> Property:
        try:
            p = Property(prop, dims, default, what=what)
        except PropertyError as exc:
            raise self.error(where, str(exc)) from None
        self.properties.append((p, clock))
        return p

    def _transform(self, ks: dict, clock: Clock, where: str) -> TransformNode:
        for name, what in (("sk", "skew"), ("rx", "3D rotation"), ("ry", "3D rotation")):
            prop = ks.get(name)
            if prop is not None and np.any(self._property(prop, 1, 0.0, where, what, clock).values != 0):
                raise self.refuse(where, f"transforms with {what}")
        pos = ks.get("p")
        if isinstance(pos, dict) and pos.get("s") is True:
            position = [self._property(pos.get(axis), 1, 0.0, where, f"position {axis}", clock) for axis in ("x", "y")]
        else:
            position = [self._property(pos, 2, [0.0, 0.0], where, "position", clock)]
        rotation = ks.get("r", ks.get("rz"))
        return TransformNode(
            clock=clock,
            anchor=self._property(ks.get("a"), 2, [0.0, 0.0], where, "anchor", clock),
            position=position,
            scale=self._property(ks.get("s"), 2, [100.0, 100.0], where, "scale", clock),
            rotation=self._property(rotation, 1, 0.0, where, "rotation", clock),
        )

    def _check_layer(self, layer: dict, where: str) -> None:
        expression = _find_expression(layer)
        if expression:
            raise self.refuse(f"{where}: {expression}", "expressions")
        if layer.get("masksProperties") or layer.get("hasMask"):
            raise self.refuse(where, "masks")
        if layer.get("tt") or layer.get("td") or layer.get("tp") is not None:
            raise self.refuse(where, "track mattes")
        if layer.get("ty") == 5:
            raise self.refuse(where, "text layers")
        if layer.get("ty") == 2:
            raise self.refuse(where, "image layers")
        if layer.get("ty") == 0 and layer.get("tm") is not None:
            raise self.refuse(where, "precompositions with time remapping")
        if layer.get("ao") == 1:
            raise self.refuse(where, "auto-oriented layers")
        if layer.get("ddd") == 1:
            raise self.refuse(where, "3D layers")
        if layer.get("ty") not in (0, 1, 3, 4):
            raise self.refuse(where, f"layers of type {layer.get('ty')}")

    def _composition(self, layers: list, clock: Clock, outer: list[TransformNode], where: str, depth: int) -> None:
        if depth > _MAX_DEPTH:
            raise self.error(where, f"precompositions nest more than {_MAX_DEPTH} deep")
        by_index = {layer.get("ind"): layer for layer in layers if isinstance(layer, dict) and "ind" in layer}
        nodes: dict[int, TransformNode] = {}  # one node per layer, so that children share their parent's

        def node(layer: dict, label: str) -> TransformNode:
            key = id(layer)
            if key not in nodes:
                layer_clock = clock.child(float(layer.get("st", 0.0)), float(layer.get("sr", 1.0)))
                nodes[key] = self._transform(layer.get("ks", {}), layer_clock, label)
            return nodes[key]

        def chain_of(layer: dict, label: str) -> list[TransformNode]:
            chain, seen = [], set()
            current = layer
            while current is not None:
                if id(current) in seen:
                    raise self.error(label, "the layers' parents form a cycle")
                seen.add(id(current))
                chain.append(node(current, f"{where}layer '{current.get('nm', current.get('ind', '?'))}'"))
                parent = current.get("parent")
                if parent is not None and parent not in by_index:
                    raise self.error(label, f"its parent {parent} is not a layer of the composition")
                current = by_index.get(parent) if parent is not None else None
            return chain + outer

        start, end = clock.local(np.array([self.ip, self.op]))
        for n, layer in enumerate(layers):
            label = f"{where}layer '{layer.get('nm', n)}'"
            self._check_layer(layer, label)
            if layer.get("hd") or layer.get("ty") == 3:
                continue
            if float(layer["ip"]) > start + 1e-9 or float(layer["op"]) < end - 1e-9:
                raise self.error(
                    label,
                    f"the layer shows only from frame {layer['ip']:g} to {layer['op']:g}; every layer must "
                    f"show for the whole animation ({start:g} to {end:g})",
                )
            chain = chain_of(layer, label)
            layer_clock = chain[0].clock
            name = str(layer.get("nm", ""))
            if layer["ty"] == 4:
                self._items(layer.get("shapes", []), chain, layer_clock, label, name, 0)
            elif layer["ty"] == 1:
                self._solid(layer, chain, layer_clock, label, name)
            else:
                asset = self.assets.get(layer.get("refId"))
                if asset is None or not isinstance(asset.get("layers"), list):
                    raise self.error(label, f"no precomposition asset '{layer.get('refId')}'")
                child = clock.child(float(layer.get("st", 0.0)), float(layer.get("sr", 1.0)))
                self._composition(asset["layers"], child, chain, f"{label} > ", depth + 1)

    def _solid(self, layer: dict, chain, clock: Clock, where: str, name: str) -> None:
        width, height = float(layer.get("sw", 0)), float(layer.get("sh", 0))
        rect = {
            "ty": "rc",
            "nm": name,
            "p": {"a": 0, "k": [width / 2, height / 2]},
            "s": {"a": 0, "k": [width, height]},
        }
        color = _hex_color(str(layer.get("sc", "#000000")))
        if color is None:
            raise self.error(where, f"the solid colour {layer.get('sc')!r} is not #rrggbb")
        self.paints.append(Paint(name, where, name, color, "nonzero", [ShapeItem(rect, chain, clock, where)]))

    def _items(self, items: list, chain, clock: Clock, where: str, layer: str, depth: int) -> list[ShapeItem]:
        if depth > _MAX_DEPTH:
            raise self.error(where, f"groups nest more than {_MAX_DEPTH} deep")
        transforms = [item for item in items if isinstance(item, dict) and item.get("ty") == "tr"]
        if transforms:
            chain = [self._transform(transforms[-1], clock, where), *chain]
        scope: list[ShapeItem] = []
        for n, item in enumerate(items):
            kind = item.get("ty")
            label = f"{where} > shape '{item.get('nm', n)}'"
            if item.get("hd"):
                continue
            if kind in SHAPES:
                scope.append(ShapeItem(item, chain, clock, label))
            elif kind == "gr":
                scope += self._items(item.get("it", []), chain, clock, label, layer, depth + 1)
            elif kind in ("fl", "gf"):
                self._fill(item, kind, scope, clock, label, layer)
            elif kind == "tm":
                raise self.refuse(label, "trim paths")
            elif kind in MODIFIERS:
                raise self.refuse(label, MODIFIERS[kind])
            elif kind not in IGNORED_STYLES:
                raise self.refuse(label, f"shapes of type '{kind}'")
        return scope

    def _fill(self, item: dict, kind: str, scope: list[ShapeItem], clock: Clock, where: str, layer: str) -> None:
        opacity = self._property(item.get("o"), 1, 100.0, where, "opacity", clock).values[0, 0]
        if opacity <= 0 or not scope:
            return
        if kind == "fl":
            color = self._property(item.get("c"), 4, [0.0, 0.0, 0.0, 1.0], where, "colour", clock).values[0, :3]
        else:
            color = _gradient_mean(item, self.error, where)
        rule = "evenodd" if item.get("r") == 2 else "nonzero"
        self.paints.append(Paint(str(item.get("nm", "")), where, layer, np.clip(color, 0.0, 1.0), rule, list(scope)))


def _find_expression(node, path: str = "") -> str | None:
    """The key path of the first expression (a property's `x` that is code) in a layer, or None."""
    if isinstance(node, dict):
        if isinstance(node.get("x"), str):
            return path or "x"
        for key, value in node.items():
            found = _find_expression(value, f"{path}.{key}" if path else str(key))
            if found:
                return found
    elif isinstance(node, list):
        for n, value in enumerate(node):
            found = _find_expression(value, f"{path}[{n}]")
            if found:
                return found
    return None


def _hex_color(text: str) -> np.ndarray | None:
    text = text.strip().lstrip("#")
    if len(text) != 6:
        return None
    try:
        return np.array([int(text[k : k + 2], 16) / 255.0 for k in (0, 2, 4)])
    except ValueError:
        return None


def _gradient_mean(item: dict, error, where: str) -> np.ndarray:
    """The mean colour of a gradient's stops (offset, r, g, b quadruples, first `p` of them)."""
    gradient = item.get("g", {})
    count = int(gradient.get("p", 0))
    values = gradient.get("k", {}).get("k", [])
    if values and isinstance(values[0], dict):  # animated: its first key
        values = values[0].get("s", [])
    stops = np.asarray(values[: 4 * count], dtype=np.float64).reshape(-1, 4) if count > 0 else np.zeros((0, 4))
    if len(stops) == 0:
        raise error(where, "a gradient fill with no colour stops")
    return stops[:, 1:].mean(axis=0)
