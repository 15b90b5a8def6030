"""PNG plots of a metrics report (`exporters.metrics`) over the animation, drawn with matplotlib's Agg.

Each plot is written to a temporary file beside its target and renamed into place, so a
failure never leaves half a picture nor clobbers an earlier one.
"""

from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from apak_scene.atomic import atomic_path

PLOT_NAMES = ("coverage", "overlap", "containment", "evenness", "crossing", "size_steadiness")
MAX_LABELLED_BARS = 40  # beyond this many elements the bar labels would overprint each other


def _series(values) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in (values or [])], dtype=np.float64)


def _axis_x(report: dict, count: int) -> tuple[np.ndarray, str]:
    times = report.get("times")
    if times and len(times) == count:
        return np.asarray(times, dtype=np.float64), "animation time t"
    return np.arange(count, dtype=np.float64), "frame"


def _save(fig: Figure, target: str) -> str:
    FigureCanvasAgg(fig)
    with atomic_path(target) as tmp:
        fig.savefig(str(tmp), format="png", dpi=100)
    return target


def _line_plot(report: dict, key: str, title: str, ylabel: str, percent: bool) -> Figure:
    section = report.get(key) or {}
    y = _series(section.get("per_frame"))
    x, xlabel = _axis_x(report, len(y))
    fig = Figure(figsize=(7.0, 3.2))
    ax = fig.add_subplot(1, 1, 1)
    scale = 100.0 if percent else 1.0
    ax.plot(x, y * scale, color="tab:blue", linewidth=1.4, marker="." if len(y) <= 60 else None)
    if section.get("mean") is not None:
        ax.axhline(
            section["mean"] * scale,
            color="tab:gray",
            linestyle="--",
            linewidth=0.8,
            label=f"mean {section['mean'] * scale:.3g}{' %' if percent else ''}",
        )
        ax.legend(loc="best", fontsize=8)
    if key == "overlap":
        slices = (section.get("slices") or {}).get("frames") or []
        between = section.get("between")
        if between and slices and len(slices) < len(y):
            idx = np.asarray([k for k in slices if 0 <= k < len(y)], dtype=np.int64)
            ax.plot(
                x[idx],
                y[idx] * scale,
                linestyle="none",
                marker="o",
                markersize=3,
                color="tab:red",
                label="slice frames",
            )
            ax.legend(loc="best", fontsize=8)
    if key == "crossing" and section.get("threshold") is not None:
        ax.axhline(
            section["threshold"] * scale,
            color="tab:red",
            linestyle=":",
            linewidth=1.0,
            label=f"threshold {section['threshold'] * scale:.3g} % ({section.get('frames_over', 0)} frames over)",
        )
        ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    fig.tight_layout()
    return fig


def _size_plot(report: dict) -> Figure:
    """Top: each element's size steadiness (1 = as steady as its script). Bottom: each element's
    area over the frames relative to its median, so the swings the bars summarise can be seen."""
    section = report.get("size_steadiness") or {}
    elements = section.get("elements") or {}
    names = list(elements)
    values = _series([elements[n].get("steadiness") for n in names])
    fig = Figure(figsize=(7.0, 5.2))
    top = fig.add_subplot(2, 1, 1)
    positions = np.arange(len(names))
    colors = ["tab:red" if n == section.get("worst") else "tab:blue" for n in names]
    top.bar(positions, np.nan_to_num(values - 1.0), bottom=1.0, color=colors, width=0.8)
    top.axhline(1.0, color="tab:gray", linewidth=0.8)
    if len(names) <= MAX_LABELLED_BARS:
        top.set_xticks(positions)
        top.set_xticklabels(names, rotation=60, ha="right", fontsize=7)
    else:
        top.set_xlabel("element")
    top.set_ylabel("steadiness\n(packed / scripted ratio)")
    median = section.get("median")
    top.set_title("Size steadiness" + (f": median {median:.3g}" if median is not None else ""))
    top.grid(True, axis="y", linewidth=0.4, alpha=0.5)
    bottom = fig.add_subplot(2, 1, 2)
    x, xlabel = _axis_x(report, int(report.get("frames") or 0))
    for name, areas in (section.get("per_frame_area") or {}).items():
        a = _series(areas)
        mid = np.nanmedian(a) if np.any(np.isfinite(a)) else np.nan
        if not mid > 0.0 or len(a) != len(x):
            continue
        worst = name == section.get("worst")
        bottom.plot(
            x,
            a / mid,
            linewidth=1.6 if worst else 0.7,
            color="tab:red" if worst else None,
            alpha=1.0 if worst else 0.6,
            label=name if worst else None,
        )
    bottom.set_xlabel(xlabel)
    bottom.set_ylabel("area / its median")
    bottom.grid(True, linewidth=0.4, alpha=0.5)
    if section.get("worst") is not None:
        bottom.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def _evenness_plot(report: dict) -> Figure:
    section = report.get("evenness") or {}
    mean = _series((section.get("mean") or {}).get("per_frame"))
    cv = _series((section.get("cv") or {}).get("per_frame"))
    x, xlabel = _axis_x(report, len(mean))
    fig = Figure(figsize=(7.0, 4.6))
    top = fig.add_subplot(2, 1, 1)
    top.plot(x, mean, color="tab:green", linewidth=1.4)
    top.set_ylabel("mean distance\n(scene units)")
    top.set_title("Evenness of the negative space")
    top.grid(True, linewidth=0.4, alpha=0.5)
    bottom = fig.add_subplot(2, 1, 2, sharex=top)
    bottom.plot(x[: len(cv)], cv, color="tab:purple", linewidth=1.4)
    bottom.set_ylabel("coefficient of\nvariation")
    bottom.set_xlabel(xlabel)
    bottom.grid(True, linewidth=0.4, alpha=0.5)
    fig.tight_layout()
    return fig


def write_metric_plots(report: dict, folder) -> list[str]:
    """coverage.png, overlap.png, containment.png, evenness.png, crossing.png and
    size_steadiness.png in `folder` (created if missing); returns their absolute paths in that
    order (`PLOT_NAMES`)."""
    target_dir = os.path.abspath(os.fspath(folder))
    os.makedirs(target_dir, exist_ok=True)
    figures = {
        "coverage": _line_plot(report, "coverage", "Coverage", "covered (% of container)", True),
        "overlap": _line_plot(report, "overlap", "Overlap", "pairwise overlap (% of container)", True),
        "containment": _line_plot(report, "containment", "Containment", "outside the container (% of container)", True),
        "evenness": _evenness_plot(report),
        "crossing": _line_plot(
            report, "crossing", "Crossing: worst pair per frame", "overlap (% of the smaller element)", True
        ),
        "size_steadiness": _size_plot(report),
    }
    return [_save(figures[name], os.path.join(target_dir, f"{name}.png")) for name in PLOT_NAMES]
