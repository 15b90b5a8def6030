"""`apak sweep`: pack one scene under many option settings and seeds, in parallel on Ray, and tabulate.

    apak sweep SCENE.usda --set kTime=0.002,0.00002 --seeds 0..1 --out DIR [--address ADDR] [--workers N]

Each variant is one combination of the `--set` values and a seed (the cross product). It runs as
one Ray task that loads the scene, overrides the options, packs, and writes into `DIR/<variant>/`:

    packed.usda     the packed stage
    check.json      the metrics of the packed stage
    thumbnail.png   four evenly spaced frames side by side
    done.json       written last, atomically: the variant's row of the summary table

A variant whose `done.json` exists (for the same option values) is not run again, so an
interrupted or partly failed sweep is finished by running the same command again, and widening
a sweep runs only the new variants. A failed variant is retried once; if it fails again
it is reported in the table (status "failed", with its error) and the others go on. Its folder
gets an `error.json` instead of `done.json`, so the next run tries it again.

`DIR/summary.csv` and `DIR/summary.md` list every variant (done, failed, running, queued, or
interrupted after Ctrl-C) and are rewritten atomically each time a result arrives. Columns:
variant, one per swept option (its attribute name), seed, then from the check report:
coverage (mean over frames of the container area covered, a fraction), overlap (mean over frames
of the overlapping area / container area), containment (worst frame's element area outside the
container / container area), temporal (mean centroid acceleration of the elements, container
sizes per s^2: lower is smoother, the paper's Fig. 16 trade-off against coverage), then
iterations, stop_reason, run_time_s (the whole variant: load, pack, write, measure), status, error.

Ray: without `address`, a new local Ray cluster is started with `workers` CPUs (all of the
machine's by default; never an already running cluster, even with RAY_ADDRESS set) and shut down
at the end, also on an error or Ctrl-C; the workers are processes of this same Python, so they
import this package as the driver does. With `address` ("auto", or "HOST:6379" of a running
cluster's head node) the sweep joins that cluster instead, runs at most `workers` variants at
once, and leaves the cluster running. Every node of such a cluster needs this package (the same
version, with its dependencies) installed in the Python that Ray runs, and must see the scene,
the files it references and the output folder at the same absolute paths (a shared file system).

Each variant runs the front's one pipeline (apak.pipeline.run): pack, write the packed stage,
render the thumbnail from it and measure it with `apak check`'s metrics.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import os
import re
import sys
import time

from apak.option_sets import attribute_name, parse_set
from apak_scene.atomic import write_text_atomic
from apak_scene.errors import SceneError

# The summary table's columns, after `variant` and one column per swept option (see SUMMARY_PATHS).
METRIC_COLUMNS = ("coverage", "overlap", "containment", "temporal")
TAIL_COLUMNS = ("seed",) + METRIC_COLUMNS + ("iterations", "stop_reason", "run_time_s", "status", "error")

DONE = "done.json"
ERROR = "error.json"
CHECK = "check.json"
PACKED = "packed.usda"
THUMBNAIL = "thumbnail.png"
THUMBNAIL_SIZE = 160  # pixels per frame of the four-frame strip

_SAFE = re.compile(r"[^A-Za-z0-9.+-]")


def parse_seeds(text: str) -> list[int]:
    """`"0..3"` -> `[0, 1, 2, 3]` (inclusive); also `"5"` and `"0,2,7"`."""
    t = text.strip()
    try:
        if ".." in t:
            a, _, b = t.partition("..")
            lo, hi = int(a), int(b)
            if hi < lo:
                raise SceneError(f"--seeds {text}: the range ends before it starts")
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(s) for s in t.split(",")]
    except ValueError:
        raise SceneError(f"--seeds {text}: expected A..B, N or N,M,...") from None
    if any(s < 0 for s in seeds):
        raise SceneError(f"--seeds {text}: seeds must be >= 0")
    return list(dict.fromkeys(seeds))


# --------------------------------------------------------------------------------------------
# variants


def _value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def variant_name(values: dict, seed: int | None) -> str:
    """A stable, filesystem-safe folder name: `kTime=0.002_seed=1`."""
    parts = [
        f"{_SAFE.sub('-', name)}={_SAFE.sub('-', _value_text(v))}"
        for name, v in values.items()
        if not (name == "seed" and seed is not None)
    ]
    if seed is not None:
        parts.append(f"seed={seed}")
    return "_".join(parts) if parts else "default"


def _normalise_sets(sets) -> list[tuple[str, list]]:
    out: list[tuple[str, list]] = []
    for s in sets or []:
        field_name, values = parse_set(s) if isinstance(s, str) else (s[0], list(s[1]))
        if not values:
            raise SceneError(f"--set {attribute_name(field_name)}: no values")
        if any(f == field_name for f, _ in out):
            raise SceneError(f"--set {attribute_name(field_name)}: given twice; list all its values in one --set")
        out.append((field_name, values))
    return out


def variants(sets, seeds) -> list[dict]:
    """The cross product of the `--set` values and the seeds, in a stable order.

    `sets`: a list of `(option_field, [values])` (what `parse_set` returns) or of `--set` strings;
    `seeds`: a list of ints, an `A..B` string, or None for the scene's own seed.
    Each variant: `{"name", "overrides": {field: value}, "values": {attributeName: value}, "seed"}`
    (`seed` None when seeds are not swept).
    """
    sets = _normalise_sets(sets)
    if isinstance(seeds, str):
        seeds = parse_seeds(seeds)
    if seeds is not None:
        seeds = [int(s) for s in seeds]
        if any(f == "seed" for f, _ in sets):
            raise SceneError("give seeds with --seeds or with --set seed=..., not both")
        if not seeds:
            raise SceneError("--seeds: no seeds")
    out = []
    for combo in itertools.product(*[values for _, values in sets]):
        for seed in seeds if seeds is not None else [None]:
            overrides = {f: v for (f, _), v in zip(sets, combo)}
            values = {attribute_name(f): v for f, v in overrides.items()}
            if seed is not None:
                overrides["seed"] = seed
            out.append(
                {
                    "name": variant_name(values, seed),
                    "overrides": overrides,
                    "values": values,
                    "seed": seed if seed is not None else overrides.get("seed"),
                }
            )
    names = [v["name"] for v in out]
    if len(set(names)) != len(names):
        raise SceneError("two variants get the same folder name; give distinct values")
    return out


def check_overrides(scene_path: str, overrides: dict) -> None:
    """Check a variant's options as `load` checks authored ones, so that a bad value fails the
    sweep before anything runs: the values are authored on the scene's settings prim in the
    session layer of a fresh stage, which is then loaded. Raises SceneError."""
    if not overrides:
        return
    from pxr import Usd

    from apak_scene.load import SCENE_API, load_stage, open_stage, option_attributes

    stage = open_stage(scene_path)
    prims = [p for p in stage.Traverse() if SCENE_API in p.GetAppliedSchemas()]
    if len(prims) != 1:
        return  # load reports a missing or repeated settings prim itself; nothing to author here
    prim = prims[0]
    full_names = {fname: full for full, fname in option_attributes().items()}
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for field_name, value in overrides.items():
            attr = prim.GetAttribute(full_names.get(field_name, ""))
            if attr:
                attr.Set(value)
    try:
        load_stage(stage, file=scene_path)
    except SceneError as e:
        raise SceneError(f"{e} (from the sweep's --set values)") from None


# --------------------------------------------------------------------------------------------
# one variant


def _write_json_atomic(path: str, data) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# The table's metric columns: where each is found in a check report, and what it is.
SUMMARY_PATHS = {
    "coverage": ("coverage", "mean"),  # mean over frames, fraction of the container's area covered
    "overlap": ("overlap", "mean"),  # mean over frames, overlapping area / container area
    "containment": ("containment", "max"),  # worst frame, element area outside the container / container area
    "temporal": ("temporal_coherence", "acceleration", "mean"),  # container sizes / s^2, lower = smoother
}


def summary_metrics(check: dict) -> dict:
    """The table's metric columns from a check report (None where the report has no such figure)."""
    out = {}
    for col, path in SUMMARY_PATHS.items():
        v = check
        for key in path:
            v = v.get(key) if isinstance(v, dict) else None
        out[col] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
    return out


def run_variant(scene_path, overrides: dict, out_dir) -> dict:
    """Load the scene, override its options, pack, and write packed.usda, check.json,
    thumbnail.png and lastly done.json into `out_dir`; return the row done.json holds."""
    from apak.api import with_options
    from apak.pipeline import run
    from apak_scene.load import load

    started = time.perf_counter()
    scene_path = os.path.abspath(os.fspath(scene_path))
    out_dir = os.path.abspath(os.fspath(out_dir))
    os.makedirs(out_dir, exist_ok=True)
    scene = load(scene_path)
    # As `apak pack` overrides options: checked, and a coarse stage that no longer fits the slices is off.
    scene = with_options(scene, **overrides)
    # One thread per variant: Ray already runs as many variants at once as there are CPUs.
    result = run(
        scene,
        os.path.join(out_dir, PACKED),
        measured=True,
        threads=1,
        render_outputs=dict(strip=os.path.join(out_dir, THUMBNAIL), size=THUMBNAIL_SIZE),
    )
    packing, check = result.packing, result.report
    if result.interrupted:
        raise RuntimeError(f"interrupted at iteration {packing.iterations}")
    _write_json_atomic(os.path.join(out_dir, CHECK), check)
    row = {
        "variant": os.path.basename(out_dir),
        "values": {attribute_name(f): v for f, v in overrides.items() if f != "seed"},
        "seed": int(packing.seed),
        **summary_metrics(check),
        "iterations": int(packing.iterations),
        "stop_reason": packing.stop_reason,
        "pack_time_s": float(packing.wall_time_s),
        "run_time_s": time.perf_counter() - started,
        "status": "done",
        "error": "",
        "device": packing.device,
        "scene": scene_path,
        "overrides": dict(overrides),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    _write_json_atomic(os.path.join(out_dir, DONE), row)
    with contextlib.suppress(OSError):
        os.unlink(os.path.join(out_dir, ERROR))
    return row


class VariantFailed(RuntimeError):
    """A variant's error, reduced to one picklable line for the trip back from a Ray worker."""


def _variant_task(scene_path: str, overrides: dict, out_dir: str) -> dict:
    try:
        return run_variant(scene_path, overrides, out_dir)
    except Exception as exc:  # noqa: BLE001 -- every error is reported in the table
        message = " ".join(str(exc).split()) or type(exc).__name__
        raise VariantFailed(f"{type(exc).__name__}: {message}") from None


# --------------------------------------------------------------------------------------------
# the table


def _read_done(folder: str, overrides: dict) -> dict | None:
    """The row of a variant finished before with these same overrides, else None."""
    try:
        with open(os.path.join(folder, DONE)) as f:
            row = json.load(f)
    except (OSError, ValueError):
        return None
    if not isinstance(row, dict) or row.get("status") != "done":
        return None
    if row.get("overrides") != json.loads(json.dumps(overrides, default=_json_default)):
        return None
    return row


def _row_cells(v: dict, row: dict | None, status: str) -> dict:
    cells = {"variant": v["name"], **{k: _value_text(x) for k, x in v["values"].items()}}
    row = row or {}
    seed = row.get("seed", v["seed"])
    cells["seed"] = "" if seed is None else str(seed)
    for col in METRIC_COLUMNS:
        x = row.get(col)
        cells[col] = "" if x is None else f"{x:.6g}"
    cells["iterations"] = str(row.get("iterations", ""))
    cells["stop_reason"] = row.get("stop_reason", "")
    rt = row.get("run_time_s")
    cells["run_time_s"] = "" if rt is None else f"{rt:.2f}"
    cells["status"] = status
    cells["error"] = row.get("error", "")
    return cells


def write_summary(out: str, columns: list[str], table: list[dict]) -> None:
    """`out/summary.csv` and `out/summary.md`, each written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    w.writerows(table)
    write_text_atomic(os.path.join(out, "summary.csv"), buf.getvalue())
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for cells in table:
        lines.append("| " + " | ".join(str(cells[c]).replace("|", "\\|") for c in columns) + " |")
    write_text_atomic(os.path.join(out, "summary.md"), "\n".join(lines) + "\n")


def _clock(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class _Bar:
    """One status line on stderr: rewritten in place on a terminal, a line per change otherwise."""

    def __init__(self, total: int, enabled: bool, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.total = total
        self.started = time.monotonic()
        self.last_text = ""
        self.shown = False

    def show(self, done: int, failed: int, running: int, skipped: int) -> None:
        if not self.enabled:
            return
        text = f"sweep: {done + failed}/{self.total} finished, {failed} failed, {running} running" + (
            f", {skipped} skipped as done before" if skipped else ""
        )
        if self.tty:
            self.stream.write(f"\r{text}, elapsed {_clock(time.monotonic() - self.started)}\x1b[K")
        elif text != self.last_text:
            self.stream.write(f"{text}, elapsed {_clock(time.monotonic() - self.started)}\n")
        else:
            return
        self.last_text = text
        self.shown = True
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------------------------
# the sweep


def _no_usage_stats() -> None:
    # A command-line tool should not report usage to Ray's servers unless the user asks.
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Fail in seconds on a HOST:PORT no Ray head answers at (ray.init would retry for minutes)."""
    import socket

    m = re.fullmatch(r"(?:ray://)?\[?([^\]\s]+?)\]?:(\d+)", address.strip())
    if not m:
        return  # "auto", "local" and the like: Ray resolves those itself
    try:
        socket.create_connection((m.group(1), int(m.group(2))), timeout=timeout).close()
    except OSError as exc:
        raise SceneError(f"cannot reach the Ray cluster at {address}: {exc.strerror or exc}") from None


def run_sweep(
    scene_path, sets, seeds, out, address: str | None = None, workers: int | None = None, progress: bool = True
) -> list[dict]:
    """Run every variant not done before as a Ray task; return the table rows in variant order.

    Each returned row is the variant's done.json (status "done"), or for a failure
    `{"variant", "values", "seed", "status": "failed", "error"}`. Raises SceneError for a bad
    scene or bad `--set` values before Ray starts.
    """
    import logging

    scene_path = os.path.abspath(os.fspath(scene_path))
    out = os.path.abspath(os.fspath(out))
    from apak_scene.load import load

    load(scene_path)  # a bad scene fails here, before anything starts
    todo = variants(sets, seeds)
    for v in todo:
        check_overrides(scene_path, v["overrides"])
    if workers is not None and workers < 1:
        raise SceneError(f"--workers must be >= 1, got {workers}")
    if address is not None:
        _check_reachable(address)
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        raise SceneError(f"cannot create the output folder: {e.strerror}", file=out) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise SceneError("the output folder is not writable", file=out)

    columns = ["variant"] + [attribute_name(f) for f, _ in _normalise_sets(sets) if f != "seed"] + list(TAIL_COLUMNS)
    rows: dict[str, dict] = {}
    status: dict[str, str] = {}
    for v in todo:
        row = _read_done(os.path.join(out, v["name"]), v["overrides"])
        if row is not None:
            rows[v["name"]], status[v["name"]] = row, "done"
        else:
            status[v["name"]] = "queued"
    skipped = len(rows)
    pending = [v for v in todo if status[v["name"]] == "queued"]
    bar = _Bar(len(todo), progress)

    def counts():
        n = {s: 0 for s in ("done", "failed", "running")}
        for s in status.values():
            if s in n:
                n[s] += 1
        return n["done"], n["failed"], n["running"]

    def publish():
        write_summary(out, columns, [_row_cells(v, rows.get(v["name"]), status[v["name"]]) for v in todo])
        bar.show(*counts(), skipped)

    publish()
    if not pending:
        bar.close()
        return [rows[v["name"]] for v in todo]

    _no_usage_stats()
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        init = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING, configure_logging=True)
        try:
            if address is None:
                ray.init(address="local", num_cpus=workers, **init)  # a new cluster, never a found one
            else:
                ray.init(address=address, **init)
        except Exception as exc:  # noqa: BLE001 -- Ray raises ConnectionError, RuntimeError, ValueError...
            where = f"join the Ray cluster at {address}" if address else "start a local Ray cluster"
            raise SceneError(f"cannot {where}: {' '.join(str(exc).split())}") from None
    in_flight: dict = {}
    try:
        # Ray itself re-runs a task once whose worker died (max_retries); a task that raised is
        # resubmitted here, once, so that its first error can be kept and told apart.
        task = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=False)(_variant_task)
        limit = workers or len(pending)
        queue = [(v, 1) for v in pending]
        first_error: dict[str, str] = {}
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                v, attempt = queue.pop(0)
                folder = os.path.join(out, v["name"])
                in_flight[task.remote(scene_path, v["overrides"], folder)] = (v, attempt)
                status[v["name"]] = "running"
            publish()
            ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=1.0)
            if not ready:
                bar.show(*counts(), skipped)
                continue
            for ref in ready:
                v, attempt = in_flight.pop(ref)
                try:
                    rows[v["name"]] = ray.get(ref)
                    status[v["name"]] = "done"
                except Exception as exc:  # noqa: BLE001 -- a failed variant never stops the others
                    message = _error_line(exc)
                    if attempt == 1:
                        first_error[v["name"]] = message
                        queue.insert(0, (v, 2))
                        continue
                    first = first_error.get(v["name"], message)
                    retried = "failed again on the retry" if first == message else f"the first try failed with: {first}"
                    failed = {
                        "variant": v["name"],
                        "values": v["values"],
                        "seed": v["seed"],
                        "status": "failed",
                        "error": f"{message} ({retried})",
                        "attempts": attempt,
                        "overrides": v["overrides"],
                        "scene": scene_path,
                    }
                    with contextlib.suppress(OSError):
                        folder = os.path.join(out, v["name"])
                        os.makedirs(folder, exist_ok=True)
                        _write_json_atomic(os.path.join(folder, ERROR), failed)
                    rows[v["name"]], status[v["name"]] = failed, "failed"
        publish()
    except BaseException:
        # Interrupted (Ctrl-C) or broken: the table says which variants did not finish.
        for v, _ in in_flight.values():
            status[v["name"]] = "interrupted"
        with contextlib.suppress(Exception):
            publish()
        raise
    finally:
        for ref in in_flight:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()
        bar.close()
    return [rows[v["name"]] for v in todo]


def _error_line(exc: BaseException) -> str:
    """One line for the table from what ray.get raised: the variant's own message where there is one."""
    cause = getattr(exc, "cause", None)
    if isinstance(cause, VariantFailed):
        return str(cause)
    text = str(exc)
    m = re.search(r"VariantFailed: (.*)", text)
    if m:
        return m.group(1).strip()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return f"{type(exc).__name__}: {lines[-1] if lines else ''}"
