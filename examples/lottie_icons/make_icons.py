"""Write the Lottie icons of this example, and the scene `apak import-lottie` makes of them.

    python examples/lottie_icons/make_icons.py [OUT_DIR]

Four looping animations, each a 100 x 100 composition at 30 frames per second, written as
plain Lottie JSON (what After Effects' bodymovin or any Lottie editor writes):

* turning_star.json: a five-pointed polystar whose layer turns once round, eased in and out;
* morphing_blob.json: a six-vertex Bézier path whose vertices and tangents are keyframed;
* flapping_bird.json: a body (ellipses) with two wings on layers parented to it, each wing a
  keyframed path, the whole bird bobbing up and down;
* bouncing_drop.json: a drop whose layer falls with an ease-in, squashes on landing and rises
  with an ease-out (Bézier easing handles on its position and scale keys).

frame.json is the container: a static rounded rectangle. Then, as the docs' getting-started
page does, the scene examples/lottie_icons.usda comes from

    apak import-lottie examples/lottie_icons/*.json --container examples/lottie_icons/frame.json \
        -o examples/lottie_icons.usda --set elementCount=16
"""

from __future__ import annotations

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = os.path.dirname(HERE)
ICONS = ("turning_star", "morphing_blob", "flapping_bird", "bouncing_drop")
SCENE_OPTIONS = ("elementCount=16",)

EASE_OUT = {"x": [0.33], "y": [0.0]}  # the handle leaving a key: slow out of it
EASE_IN = {"x": [0.67], "y": [1.0]}  # the handle reaching the next key: slow into it
FALL_OUT = {"x": [0.5], "y": [0.0]}  # gravity: slow at the top, fast at the bottom
FALL_IN = {"x": [1.0], "y": [1.0]}
RISE_OUT = {"x": [0.0], "y": [0.0]}
RISE_IN = {"x": [0.5], "y": [1.0]}


def static(value) -> dict:
    return {"a": 0, "k": value}


def keyed(*keys) -> dict:
    """Keyframes from (frame, value[, out handle, in handle]) tuples; the last key ends the motion."""
    frames = []
    for key in keys:
        frame, value, *handles = key
        entry = {"t": frame, "s": value if isinstance(value, list) else [value]}
        if handles:
            entry["o"], entry["i"] = handles
        frames.append(entry)
    return {"a": 1, "k": frames}


def transform(position=(0, 0), anchor=(0, 0), rotation=0, scale=(100, 100)) -> dict:
    def prop(value):
        return value if isinstance(value, dict) else static(list(value) if isinstance(value, tuple) else value)

    return {"a": prop(anchor), "p": prop(position), "s": prop(scale), "r": prop(rotation), "o": static(100)}


def group_transform() -> dict:
    return {"ty": "tr", **transform()}


def fill(rgb, name="fill") -> dict:
    return {"ty": "fl", "nm": name, "c": static([*rgb, 1]), "o": static(100), "r": 1}


def group(name: str, *items) -> dict:
    return {"ty": "gr", "nm": name, "it": [*items, group_transform()]}


def bezier(vertices, ins, outs) -> dict:
    return {"c": True, "v": vertices, "i": ins, "o": outs}


def layer(index: int, name: str, shapes: list, ks: dict, frames: int, parent: int | None = None) -> dict:
    out = {"ty": 4, "ind": index, "nm": name, "ip": 0, "op": frames, "st": 0, "ks": ks, "shapes": shapes}
    if parent is not None:
        out["parent"] = parent
    return out


def animation(name: str, frames: int, layers: list) -> dict:
    return {"v": "5.7.4", "nm": name, "fr": 30, "ip": 0, "op": frames, "w": 100, "h": 100, "layers": layers}


def turning_star() -> dict:
    star = {
        "ty": "sr",
        "nm": "star",
        "sy": 1,
        "pt": static(5),
        "p": static([0, 0]),
        "or": static(40),
        "ir": static(17),
        "os": static(0),
        "is": static(0),
        "r": static(0),
    }
    # The turn is on the group's transform: rlottie (which the tests play the files in) reads a
    # layer's rotation only under the key "rz", a group's under "r" as the specification has it.
    turn = keyed((0, 0, EASE_OUT, EASE_IN), (60, 360))
    turning = {"ty": "gr", "nm": "star", "it": [star, fill((1.0, 0.78, 0.1)), {"ty": "tr", **transform(rotation=turn)}]}
    return animation("turning star", 60, [layer(1, "star", [turning], transform(position=(50, 50)), 60)])


def _blob(radii) -> dict:
    """A closed six-vertex blob, vertex k at radius radii[k], with tangents along the circle."""
    import math

    vertices, ins, outs = [], [], []
    for k, radius in enumerate(radii):
        angle = 2 * math.pi * k / len(radii)
        c, s = math.cos(angle), math.sin(angle)
        handle = 0.36 * radius  # about a circle's tangent for six segments
        vertices.append([round(radius * c, 3), round(radius * s, 3)])
        outs.append([round(-s * handle, 3), round(c * handle, 3)])
        ins.append([round(s * handle, 3), round(-c * handle, 3)])
    return bezier(vertices, ins, outs)


def morphing_blob() -> dict:
    calm, stretched, lumpy = [30] * 6, [40, 24, 36, 22, 40, 28], [26, 38, 24, 38, 26, 36]
    shape = {
        "ty": "sh",
        "nm": "blob",
        "ks": keyed(
            (0, [_blob(calm)], EASE_OUT, EASE_IN),
            (30, [_blob(stretched)], EASE_OUT, EASE_IN),
            (60, [_blob(lumpy)], EASE_OUT, EASE_IN),
            (90, [_blob(calm)]),
        ),
    }
    ks = transform(position=(50, 50))
    return animation("morphing blob", 90, [layer(1, "blob", [group("blob", shape, fill((0.3, 0.75, 0.45)))], ks, 90)])


def _wing(tip_y: float, side: int) -> dict:
    """A wing from the shoulder (0, 0) out to a tip at (side * 30, tip_y), its edges bowed."""
    tip = [side * 30, tip_y]
    return bezier(
        [[0, -4], tip, [0, 5]],
        [[0, 0], [side * -8, -3], [side * 10, 4]],
        [[side * 12, -6], [side * -6, 6], [0, 0]],
    )


def flapping_bird() -> dict:
    frames = 24
    body = group(
        "body",
        {"ty": "el", "nm": "torso", "p": static([0, 0]), "s": static([44, 26])},
        {"ty": "el", "nm": "head", "p": static([22, -10]), "s": static([16, 16])},
        fill((0.25, 0.45, 0.85), "plumage"),
    )
    bob = keyed((0, [50, 54], EASE_OUT, EASE_IN), (12, [50, 48], EASE_OUT, EASE_IN), (24, [50, 54]))
    layers = [layer(1, "body", [body], transform(position=bob), frames)]
    for index, (name, side) in enumerate((("near wing", -1), ("far wing", 1)), start=2):
        flap = {
            "ty": "sh",
            "nm": "wing",
            "ks": keyed(
                (0, [_wing(-26, side)], EASE_OUT, EASE_IN),
                (12, [_wing(18, side)], EASE_OUT, EASE_IN),
                (24, [_wing(-26, side)]),
            ),
        }
        colour = (0.15, 0.3, 0.7) if side < 0 else (0.35, 0.55, 0.95)
        shapes = [group(name, flap, fill(colour, name))]
        layers.insert(0 if side < 0 else 1, layer(index, name, shapes, transform(position=(0, -2)), frames, parent=1))
    return animation("flapping bird", frames, layers)


def bouncing_drop() -> dict:
    frames = 40
    drop = {
        "ty": "sh",
        "nm": "drop",
        "ks": static(
            bezier(
                [[0, -22], [14, 4], [0, 18], [-14, 4]],
                [[0, 0], [0, -10], [8, 0], [0, 8]],
                [[0, 0], [0, 8], [-8, 0], [0, -10]],
            )
        ),
    }
    fall = keyed(
        (0, [50, 28], FALL_OUT, FALL_IN),
        (18, [50, 76], EASE_OUT, EASE_IN),
        (22, [50, 76], RISE_OUT, RISE_IN),
        (40, [50, 28]),
    )
    squash = keyed(
        (0, [100, 100], EASE_OUT, EASE_IN),
        (16, [100, 100], EASE_OUT, EASE_IN),
        (20, [125, 80], EASE_OUT, EASE_IN),
        (24, [100, 100]),
    )
    ks = transform(position=fall, anchor=(0, 18), scale=squash)
    return animation(
        "bouncing drop", frames, [layer(1, "drop", [group("drop", drop, fill((0.2, 0.6, 0.95)))], ks, frames)]
    )


def frame() -> dict:
    box = {"ty": "rc", "nm": "frame", "p": static([200, 150]), "s": static([380, 280]), "r": static(60)}
    return animation(
        "frame", 1, [layer(1, "frame", [group("frame", box, fill((0.85, 0.85, 0.85)))], transform(), 1)]
    ) | {
        "w": 400,
        "h": 300,
    }


def write_icons(out_dir: str = HERE) -> list[str]:
    """The icon and container files; returns their paths, icons first."""
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for name, make in [*((n, globals()[n]) for n in ICONS), ("frame", frame)]:
        path = os.path.join(out_dir, f"{name}.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(make(), f, indent=1)
            f.write("\n")
        written.append(path)
    return written


def main(out_dir: str = HERE, scene: str = os.path.join(EXAMPLES, "lottie_icons.usda")) -> list[str]:
    sys.path.insert(0, os.path.dirname(EXAMPLES))
    from apak.cli import main as apak

    *icons, container = write_icons(out_dir)
    sets = [arg for option in SCENE_OPTIONS for arg in ("--set", option)]
    if apak(["import-lottie", *icons, "--container", container, "-o", scene, *sets]) != 0:
        raise SystemExit(2)
    return [*icons, container, scene]


if __name__ == "__main__":
    for path in main(*sys.argv[1:2]):
        print("wrote", path)
