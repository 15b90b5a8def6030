"""Author the example scenes: examples/library/animals.usda and examples/<name>.usda.

    python examples/make_examples.py [OUT_DIR]

library/animals.usda is an element library (every built-in element under /Library,
sharing defaults through the class prim /_LibraryElementDefaults); aquatic.usda
brings its animals in from it by `references`. The other scenes are
self-contained, their shared element values in the class prim /_ElementDefaults
that each element `inherits`. The scenes themselves are defined in
apak_scene/examples.py, so `apak demo` and these files agree.
"""

from __future__ import annotations

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from apak_scene.author import scene_rate, write_library, write_scene  # noqa: E402
from apak_scene.examples import USES_LIBRARY, example_scenes, library_elements  # noqa: E402


def main(out_dir: str = HERE) -> list[str]:
    os.makedirs(os.path.join(out_dir, "library"), exist_ok=True)
    scenes = example_scenes()
    # The library says the rate of the scenes that reference it: USD would rescale its time samples otherwise.
    (rate,) = {scene_rate(scenes[name]) for name in USES_LIBRARY}
    written = [
        write_library(library_elements(), os.path.join(out_dir, "library", "animals.usda"), time_codes_per_second=rate)
    ]
    for name, scene in scenes.items():
        lib = "library/animals.usda" if name in USES_LIBRARY else None
        written.append(write_scene(scene, os.path.join(out_dir, f"{name}.usda"), library_file=lib))
    return written


if __name__ == "__main__":
    for path in main(*sys.argv[1:2]):
        print("wrote", path)
