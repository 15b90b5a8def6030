"""How much artwork a slice's boundary samples leave out, at the requested count and at the automatic one.

    python -m benchmarks.art_coverage [--samples 14] [--threshold 0.01] [--json FILE] [SCENE.usda ...]

For every element (library and guided) of every scene (default: examples/*.usda, the icon scene
examples/icons/icon_heart.usda among them), with the scene's interior spacing:

* ``cut@N``: the *sampling outside share* at N = --samples: the share of the artwork's area (the
  even-odd fill of its silhouette) outside the polygon of N samples evenly spaced by arc length on
  the outline offset by Δs, best phase (`solver.elements.slice_mesh.sampling_outside_share`). This is what N
  samples cut off before the coverage strategy inflates the offset to cover the art again.
* ``auto``: the count `build_slice` chooses (N stepped up 14 -> 20 -> 28 -> 40 -> 56 while cut > the
  threshold) and ``cut@auto`` the share there.
* ``mesh@N`` / ``mesh@auto``: the share of the art outside the *built* slice's outer boundary
  polygon (`art_outside_share`, 0 up to round-off: the coverage strategy guarantees it).
* ``d@N`` / ``d@auto``: the effective offset the coverage strategy needed (Δs is 0.04 in every
  scene here), and ``A@N`` / ``A@auto``: the slice area over the area of the Δs-offset silhouette
  (the empty space the inflation adds).
* ``fit`` / ``A@fit``: the boundary vertex count and the same area ratio of the default *fitted*
  boundary (`build_slice(boundary_sampling="fitted")`, the even columns above are
  ``boundary_sampling="even"``), and ``/art``: the slice area over the art's own area, even (at
  the automatic count) and fitted: what bounds the coverage a packing of these slices can reach.

The summary gives median and max over distinct artworks (an element used by several scenes counts
once) for the gallery and for the icons, and lists the elements that got more samples.
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

import apak_scene  # noqa: E402  (registers the schema)
from solver.elements.slice_mesh import DEFAULT_OUTSIDE_THRESHOLD, art_outside_share, art_region, build_slice  # noqa: E402

ICON_SCENE = "icon_heart.usda"


def _digest(element) -> str:
    h = hashlib.sha1()
    for p in element.paths:
        for loop in p.keys[0].loops:
            h.update(np.ascontiguousarray(loop, dtype=np.float64).tobytes())
    return h.hexdigest()


def measure(element, samples: int, interior_spacing: float, threshold: float) -> dict:
    t0 = time.process_time()
    fixed = build_slice(
        element,
        boundary_samples=samples,
        interior_spacing=interior_spacing,
        boundary_sampling="even",
        outside_threshold=None,
    )
    t1 = time.process_time()
    auto = build_slice(
        element,
        boundary_samples=samples,
        interior_spacing=interior_spacing,
        boundary_sampling="even",
        outside_threshold=threshold,
    )
    t2 = time.process_time()
    fitted = build_slice(
        element,
        boundary_samples=samples,
        interior_spacing=interior_spacing,
        boundary_sampling="fitted",
        outside_threshold=threshold,
    )
    t3 = time.process_time()
    art = art_region(fixed.path_loops)
    dilated = art.buffer(fixed.offset, quad_segs=32).area
    return {
        "count_fitted": fitted.boundary_count,
        "area_fitted": fitted.slice_polygon().area / dilated,
        "over_art_auto": auto.slice_polygon().area / art.area,
        "over_art_fitted": fitted.slice_polygon().area / art.area,
        "mesh_fitted": art_outside_share(fitted),
        "vertices_fitted": fitted.vertex_count,
        "build_s_fitted": t3 - t2,
        "cut_fixed": fixed.requested_outside_share,
        "count": auto.boundary_count,
        "cut_auto": auto.sampling_outside_share,
        "mesh_fixed": art_outside_share(fixed),
        "mesh_auto": art_outside_share(auto),
        "d_fixed": fixed.effective_offset,
        "d_auto": auto.effective_offset,
        "area_fixed": fixed.slice_polygon().area / dilated,
        "area_auto": auto.slice_polygon().area / dilated,
        "vertices_fixed": fixed.vertex_count,
        "vertices_auto": auto.vertex_count,
        "build_s_fixed": t1 - t0,
        "build_s_auto": t2 - t1,
    }


def _stats(rows: list[dict], key: str) -> tuple[float, float]:
    v = np.array([r[key] for r in rows], dtype=np.float64)
    return (float(np.median(v)), float(v.max())) if len(v) else (float("nan"), float("nan"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", help="scene files (default: examples/*.usda)")
    parser.add_argument("--samples", type=int, default=14, help="the requested boundary sample count")
    parser.add_argument("--threshold", type=float, default=DEFAULT_OUTSIDE_THRESHOLD)
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    files = args.scenes or sorted(glob.glob(os.path.join(ROOT, "examples", "*.usda"))) + [
        os.path.join(ROOT, "examples", "icons", ICON_SCENE)
    ]

    rows = []
    seen: dict[str, dict] = {}
    print(f"requested {args.samples} samples, threshold {args.threshold:.2%}")
    print(
        f"{'scene':<24}{'element':<18}{'cut@N':>8}{'auto':>6}{'cut@auto':>9}{'mesh@N':>9}{'mesh@auto':>10}"
        f"{'d@N':>7}{'d@auto':>7}{'A@N':>6}{'A@auto':>7}{'fit':>5}{'A@fit':>7}{'/art even':>10}{'/art fit':>9}"
    )
    for f in files:
        scene = apak_scene.load(f)
        elements = list(scene.library) + [g.element for g in scene.guides]
        for e in elements:
            key = _digest(e) + f":{scene.options.interior_spacing}"
            r = (
                dict(seen[key])
                if key in seen
                else measure(e, args.samples, scene.options.interior_spacing, args.threshold)
            )
            duplicate = key in seen
            seen.setdefault(key, r)
            r.update(
                scene=os.path.basename(f), element=e.name, duplicate=duplicate, icon=os.path.basename(f) == ICON_SCENE
            )
            rows.append(r)
            print(
                f"{r['scene']:<24}{e.name:<18}{r['cut_fixed']:>8.2%}{r['count']:>6}{r['cut_auto']:>9.2%}"
                f"{r['mesh_fixed']:>9.1e}{r['mesh_auto']:>10.1e}{r['d_fixed']:>7.3f}{r['d_auto']:>7.3f}"
                f"{r['area_fixed']:>6.2f}{r['area_auto']:>7.2f}{r['count_fitted']:>5}{r['area_fitted']:>7.2f}"
                f"{r['over_art_auto']:>10.2f}{r['over_art_fitted']:>9.2f}"
            )

    print()
    for label, icon in (("gallery", False), ("icons", True)):
        group = [r for r in rows if r["icon"] == icon and not r["duplicate"]]
        if not group:
            continue
        (m14, x14), (ma, xa) = _stats(group, "cut_fixed"), _stats(group, "cut_auto")
        (am14, ax14), (ama, axa) = _stats(group, "area_fixed"), _stats(group, "area_auto")
        raised = sorted(
            {f"{r['element']} ({r['count']})" for r in rows if r["icon"] == icon and r["count"] > args.samples}
        )
        print(
            f"{label}: {len(group)} distinct elements; cut@{args.samples} median {m14:.2%} max {x14:.2%}; "
            f"cut@auto median {ma:.2%} max {xa:.2%}; mesh share max "
            f"{max(max(r['mesh_fixed'], r['mesh_auto']) for r in group):.1e}; slice area / Δs-silhouette "
            f"median {am14:.2f} -> {ama:.2f}, max {ax14:.2f} -> {axa:.2f}"
        )
        print(f"  more samples: {', '.join(raised) if raised else 'none'}")
        (oa, oax), (of, ofx) = _stats(group, "over_art_auto"), _stats(group, "over_art_fitted")
        print(
            f"  slice area / art: even median {oa:.2f} max {oax:.2f}; fitted median {of:.2f} max {ofx:.2f}; "
            f"fitted mesh share max {max(r['mesh_fitted'] for r in group):.1e}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"samples": args.samples, "threshold": args.threshold, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
