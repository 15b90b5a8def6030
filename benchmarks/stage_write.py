"""What a pack costs after its last iteration: the frames cut from the packing and the packed
stage written with them, as `apak pack` does (apak.pipeline.write_stage).

    python -m benchmarks.stage_write SCENE.usda [--iterations 3] [--repeat 3] [--out DIR] [--json FILE]

SCENE is packed for --iterations iterations at full resolution (no coarse stage): the packing has
the topology, the frame count and the time samples of a finished pack, whatever its sizes. Then,
--repeat times: `frames_from_packing`, then `write_packed_stage` to DIR/stage.usda (wall time,
one process). Prints the medians and the sha256 of the stage, the same for every write and for
every writer that keeps the bytes (the pack's wall time is set to 0 first: it differs run by run).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def short_packing(scene_path: str, iterations: int):
    from apak.api import load, with_options
    from solver.run.loop import pack

    packing = pack(with_options(load(scene_path), max_iterations=iterations, coarse_slices=0), threads=1)
    packing.wall_time_s = 0.0
    return packing


def timed_writes(packing, folder: str, repeat: int) -> dict:
    from exporters.usd_stage import write_packed_stage
    from solver.result.frames import frames_from_packing

    target = os.path.join(folder, "stage.usda")
    frames_s, write_s, digests = [], [], []
    for _ in range(repeat):
        started = time.perf_counter()
        frames = frames_from_packing(packing)
        frames_s.append(time.perf_counter() - started)
        started = time.perf_counter()
        write_packed_stage(packing, target, frames=frames)
        write_s.append(time.perf_counter() - started)
        with open(target, "rb") as f:
            data = f.read()
        digests.append(hashlib.sha256(data).hexdigest()[:16])
    return {
        "frames_s": frames_s,
        "write_s": write_s,
        "frames_median_s": statistics.median(frames_s),
        "write_median_s": statistics.median(write_s),
        "bytes": len(data),
        "sha256": digests,
        "frames": packing.frames,
        "elements": len(packing.elements),
        "path": target,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", help="folder for the stage (default: a temporary one)")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    import warp as wp

    from benchmarks.provenance import machine

    wp.config.quiet = True
    packing = short_packing(args.scene, args.iterations)
    with tempfile.TemporaryDirectory() as scratch:
        result = timed_writes(packing, args.out or scratch, args.repeat)
    same = len(set(result["sha256"])) == 1
    print(
        f"{result['elements']} elements, {result['frames']} frames: frames {result['frames_median_s']:.2f} s, "
        f"write {result['write_median_s']:.2f} s (medians of {args.repeat}); {result['bytes']:,} bytes, "
        f"sha256 {result['sha256'][0]}{'' if same else ' (DIFFERENT between writes)'}"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine("cpu"), "args": vars(args), **result}, f, indent=1)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
