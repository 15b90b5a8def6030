"""Every flag checked before work: output extensions and locations, --slices against
a scene's coarse stage, --device cuda without a GPU, Warp kept quiet, --version and help texts,
validate over many files, the pack's time-left estimate, and render's and check's progress."""

from __future__ import annotations

import argparse
import io
import math
import os
import subprocess
import sys
import warnings
from importlib.metadata import version
from pathlib import Path

import pytest
from scenes import small_scene

import apak
import apak.progress as progress_module
from apak.cli import build_parser, main
from apak.progress import ProgressLine, StopCriteria, TimeLeft, WorkLine
from apak_scene.author import write_scene
from solver.run.loop import Progress

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("cli_flags")

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "examples" / "demo.usda"
AQUATIC = ROOT / "examples" / "aquatic.usda"
GOOD = ROOT / "tests" / "data" / "bad" / "good"
TINY_PACK = ["--max-iterations", "20", "--slices", "4"]


def run_main(argv, capfd) -> tuple[int, str, str]:
    """apak.cli.main in this process: (exit status, stdout, stderr)."""
    capfd.readouterr()
    code = main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


def the_error_line(code: int, err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, f"exit status {code}; stderr: {err}"
    assert len(lines) == 1 and lines[0].startswith("apak: error: "), err
    assert "Traceback" not in err
    return lines[0]


def files_under(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture(scope="module")
def packed(tmp_path_factory) -> Path:
    """A small packed stage of 12 frames."""
    folder = tmp_path_factory.mktemp("flags")
    scene = write_scene(small_scene(count=3, slices=8, frames=12, max_iterations=60), folder / "scene.usda")
    stage = folder / "packed.usda"
    assert main(["pack", str(scene), "-o", str(stage), "--quiet"]) == 0
    return stage


# --------------------------------------------------------------------------- 1. outputs, before any work


def output_cases(tmp: Path, stage: str) -> dict[str, tuple[list, str]]:
    """name -> (argv, the file the error must name). The stage given to render and check does
    not exist: an error naming the output shows the check came before the stage was read."""
    a_file = tmp / "a_file"
    a_file.write_text("not a folder\n")
    demo = [DEMO, *TINY_PACK]
    cases = {
        "pack -o .png": (["pack", *demo, "-o", tmp / "out.png"], "out.png"),
        "pack --render onto a file": (["pack", *demo, "-o", tmp / "out.usda", "--render", a_file], str(a_file)),
        "render --gif .mp4": (["render", stage, "--gif", tmp / "x.mp4"], "x.mp4"),
        "render --mp4 .gif": (["render", stage, "--mp4", tmp / "x.gif"], "x.gif"),
        "render --strip .jpg": (["render", stage, "--strip", tmp / "x.jpg"], "x.jpg"),
        "render --envelopes .obj": (["render", stage, "--envelopes", tmp / "x.obj"], "x.obj"),
        "render --spacetime .jpg": (["render", stage, "--spacetime", tmp / "x.jpg"], "x.jpg"),
        "render --lottie .svg": (["render", stage, "--lottie", tmp / "x.svg"], "x.svg"),
        "render --svg-animated .json": (["render", stage, "--svg-animated", tmp / "x.json"], "x.json"),
        "render --png onto a file": (["render", stage, "--png", a_file], str(a_file)),
        "render --gif under a file": (["render", stage, "--gif", a_file / "x.gif"], str(a_file)),
        "check --json .txt": (["check", stage, "--json", tmp / "r.txt"], "r.txt"),
        "check --export-mjcf .txt": (["check", stage, "--export-mjcf", "0", tmp / "f.txt"], "f.txt"),
        "check --plots onto a file": (["check", stage, "--plots", a_file], str(a_file)),
        "import-svg -o .svg": (
            ["import-svg", GOOD / "element.svg", "--container", GOOD / "container.svg", "-o", tmp / "scene.svg"],
            "scene.svg",
        ),
    }
    assert sorted(cases) == sorted(CASE_NAMES)
    return cases


CASE_NAMES = [
    "pack -o .png",
    "pack --render onto a file",
    "render --gif .mp4",
    "render --mp4 .gif",
    "render --strip .jpg",
    "render --envelopes .obj",
    "render --spacetime .jpg",
    "render --lottie .svg",
    "render --svg-animated .json",
    "render --png onto a file",
    "render --gif under a file",
    "check --json .txt",
    "check --export-mjcf .txt",
    "check --plots onto a file",
    "import-svg -o .svg",
]


@pytest.mark.parametrize("name", CASE_NAMES)
def test_a_bad_output_is_refused_before_any_work(name, tmp_path, capfd):
    argv, named = output_cases(tmp_path, str(tmp_path / "missing_stage.usda"))[name]
    before = files_under(tmp_path)
    code, _, err = run_main(argv, capfd)
    line = the_error_line(code, err)
    assert named in line, line
    assert "missing_stage" not in line, "the stage was read before the output was checked"
    assert files_under(tmp_path) == before, "something was written (a checkpoint?)"


def test_export_mjcf_frame_is_checked_before_measuring(packed, tmp_path, capfd):
    code, _, err = run_main(["check", packed, "--export-mjcf", "x", tmp_path / "f.xml"], capfd)
    assert "FRAME must be a frame number" in the_error_line(code, err)
    code, _, err = run_main(["check", packed, "--export-mjcf", "99", tmp_path / "f.xml"], capfd)
    assert "frame 99 is not in 0..11" in the_error_line(code, err)
    assert not (tmp_path / "f.xml").exists()


# --------------------------------------------------------------------------- 2. --slices and coarseSlices


def test_an_automatic_coarse_stage_fits_any_slice_count(capfd):
    """An example that leaves coarseSlices automatic: --slices 8 packs directly, with nothing to note."""
    heart_stars = ROOT / "examples" / "heart_stars.usda"
    options = apak.load(heart_stars).options
    assert (options.coarse_slices, options.coarse_stage_slices()) == (-1, 6)
    code, out, err = run_main(["stats", heart_stars, "--slices", "8", "--json"], capfd)
    assert code == 0 and not [line for line in err.splitlines() if line.strip()], err
    assert '"slices"' in out


def test_pack_with_small_slices_notes_unless_quiet(tmp_path, capfd):
    scene = write_scene(small_scene(count=3, slices=16, frames=6, coarse_slices=6), tmp_path / "scene.usda")
    argv = ["pack", scene, "-o", tmp_path / "packed.usda", "--slices", "4", "--max-iterations", "5"]
    code, _, err = run_main(argv, capfd)
    assert code == 0, err
    assert sum(line.startswith("apak: note: slices 4 ") for line in err.splitlines()) == 1, err
    code, _, err = run_main([*argv, "--quiet"], capfd)
    assert code == 0 and err.strip() == "", err


def test_the_api_turns_the_coarse_stage_off_with_a_warning():
    scene = small_scene(slices=16, coarse_slices=10)
    with pytest.warns(apak.api.OptionAdjusted, match="coarseSlices 0"):
        fitted = apak.with_options(scene, slices=8)
    assert (fitted.options.slices, fitted.options.coarse_slices) == (8, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a coarse stage that still fits is kept, silently
        assert apak.with_options(scene, slices=12).options.coarse_slices == 10
        assert apak.with_options(scene, slices=1).options.coarse_slices == 10  # static: no stages at all
    with pytest.raises(apak.SceneError, match="coarseSlices"):
        apak.with_options(scene, slices=8, coarse_slices=10)  # both given: checked as given


# --------------------------------------------------------------------------- 3. --device cuda without a GPU


@pytest.mark.parametrize("command", ["pack", "demo"])
def test_device_cuda_without_a_gpu_is_one_line(command, tmp_path, capfd):
    from apak.pipeline import cuda_device_count

    count = cuda_device_count()
    device = "cuda" if count == 0 else f"cuda:{count}"  # with a GPU: one past the last device
    argv = {
        "pack": ["pack", DEMO, "-o", tmp_path / "out.usda", *TINY_PACK],
        "demo": ["demo", "--out", tmp_path / "demo"],
    }[command]
    code, _, err = run_main([*argv, "--device", device], capfd)
    line = the_error_line(code, err)
    if count == 0:
        assert line == "apak: error: --device cuda: no CUDA device is available on this machine"
    else:
        assert f"this machine has {count} CUDA device" in line, line
    assert files_under(tmp_path) == []


# --------------------------------------------------------------------------- 4. Warp stays quiet


def run_apak(*argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "apak.cli", *map(str, argv)], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_warp_prints_nothing_unless_verbose(tmp_path):
    validate = run_apak("validate", DEMO, cwd=tmp_path)
    assert validate.returncode == 0 and "Warp" not in validate.stderr, validate.stderr
    pack = run_apak("pack", DEMO, "-o", tmp_path / "a.usda", *TINY_PACK, cwd=tmp_path)
    assert pack.returncode == 0, pack.stderr
    assert "Warp" not in pack.stderr, pack.stderr
    assert "iteration" in pack.stderr  # the progress line still shows
    loud = run_apak("--verbose", "pack", DEMO, "-o", tmp_path / "b.usda", *TINY_PACK, cwd=tmp_path)
    assert loud.returncode == 0 and "Warp" in loud.stderr, loud.stderr


# --------------------------------------------------------------------------- 5. --version and help


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"apak {version('animationpak')}"


def test_every_flag_of_every_command_has_help():
    parser = build_parser()
    missing = []
    parsers = {"apak": parser}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            parsers.update({f"apak {name}": p for name, p in action.choices.items()})
    for name, p in parsers.items():
        for action in p._actions:
            if not isinstance(action, argparse._HelpAction) and not (action.help or "").strip():
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert len(parsers) > 8 and not missing


def test_verbose_goes_before_or_after_the_command():
    parser = build_parser()
    assert parser.parse_args(["--verbose", "validate", "x.usda"]).verbose
    assert parser.parse_args(["validate", "x.usda", "--verbose"]).verbose
    assert not parser.parse_args(["validate", "x.usda"]).verbose


# --------------------------------------------------------------------------- 6. validate reports every file


def test_validate_reports_every_file(tmp_path, capfd):
    bad = ROOT / "tests" / "data" / "bad" / "usd" / "bad_device.usda"
    missing = tmp_path / "missing.usda"
    code, out, err = run_main(["validate", DEMO, missing, bad, GOOD / "scene.usda"], capfd)
    assert code == 2
    assert f"{DEMO}: ok" in out and f"{GOOD / 'scene.usda'}: ok" in out
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 2, err
    assert str(missing) in lines[0] and str(bad) in lines[1] and all(line.startswith("apak: error: ") for line in lines)
    assert run_main(["validate", DEMO], capfd)[0] == 0


# --------------------------------------------------------------------------- 7. the time-left estimate

RATE = 100.0  # iterations per second of the synthetic runs
WINDOW = 200


def record(iteration, mean_g, open_slices=50, stage="full", max_iterations=30000, coarse_share=0.0) -> Progress:
    return Progress(
        iteration, max_iterations, 1.0, mean_g, 5.0, open_slices, 60, RATE, iteration / RATE, 0.05, stage, coarse_share
    )


def stalling_run(noise: float, threshold: float = 0.01) -> tuple[dict[int, float], int]:
    """Mean g at each window boundary of a run whose growth per window falls as 1 / windows
    (times a wobble of +-`noise`), and the boundary at which the stall test stops it."""
    means, g, boundary = {0: 1.0}, 1.0, 0
    while True:
        boundary += WINDOW
        growth = 0.205 * WINDOW / boundary * (1.0 + noise * math.sin(2.3 * boundary / WINDOW))
        g *= 1.0 + growth
        means[boundary] = g
        if boundary >= 2 * WINDOW and growth < threshold:
            return means, boundary


def estimates(means: dict[int, float], stop: int, criteria: StopCriteria, **fields) -> list[tuple[int, float | None]]:
    """(iteration, estimated seconds left) at every record (one per 10 iterations) up to `stop`."""
    time_left = TimeLeft(criteria)
    out = []
    for i in range(10, stop + 1, 10):
        start = i // WINDOW * WINDOW
        end = means.get(start + WINDOW, means[start])
        mean_g = means[start] + (end - means[start]) * (i - start) / WINDOW  # within a window: linear
        out.append((i, time_left.update(record(i, mean_g, **fields))))
    return out


STALL = StopCriteria(stall_window=WINDOW, stall_growth=0.01)


def test_a_clean_stall_is_foreseen_exactly():
    means, stop = stalling_run(noise=0.0)
    seen = estimates(means, stop, STALL)
    # No estimate before two growth figures (at 400 and 600): the first window only sets the reference.
    assert all(left is None for i, left in seen if i < 3 * WINDOW)
    for i, left in seen:
        if i >= 3 * WINDOW:
            assert left == pytest.approx((stop - i) / RATE, abs=0.11), i


def test_a_noisy_stall_estimate_converges():
    means, stop = stalling_run(noise=0.2)
    seen = [(i, left, (stop - i) / RATE) for i, left in estimates(means, stop, STALL) if left is not None]
    assert seen and seen[0][0] >= 3 * WINDOW  # from the second growth figure on

    def error(rows):
        return sum(abs(left - actual) for _, left, actual in rows) / len(rows)

    # Seconds off, on average, over the first and the last third of the estimates: the run takes 42 s.
    third = len(seen) // 3
    early, late = error(seen[:third]), error(seen[-third:])
    assert late < 0.25 * early and late < 4.0, (early, late)


def test_a_flat_start_shows_elapsed_only():
    # Mean g grows by the same 5 % every window and no slice closes: no trend to extrapolate.
    means = {b: 1.05 ** (b // WINDOW) for b in range(0, 3001, WINDOW)}
    assert all(left is None for _, left in estimates(means, 3000, STALL))
    stream = io.StringIO()
    line = ProgressLine(stream, interval=0.0, criteria=STALL)
    for i in range(10, 1001, 10):
        line(record(i, means[i // WINDOW * WINDOW]))
    last = stream.getvalue().splitlines()[-1]
    assert last.endswith("elapsed 0:00:10") and "left" not in last, last


def test_a_refine_only_full_stage_is_estimated_to_end_after_its_settle_period():
    criteria = StopCriteria(stall_window=WINDOW, stall_growth=0.01, refine_iterations=300, refine_only=True)
    time_left = TimeLeft(criteria)
    for i in range(10, 1001, 10):
        time_left.update(record(i, 1.0 + i / 1000, open_slices=max(1, 40 - i // 25), stage="coarse", coarse_share=0.25))
    for i in range(1010, 1301, 10):  # the full stage from 1000, still growing fast: it ends at 1300 all the same
        left = time_left.update(record(i, 2.0 + i / 100, open_slices=30, coarse_share=0.25))
        assert left == pytest.approx((1300 - i) / RATE), i


def test_a_run_the_solver_plans_without_a_coarse_stage_has_no_settle_period():
    # The same criteria, but the solver found no coarse stage worth running (a fast script): the
    # full stage is the whole run, so it neither ends after a settle period nor is held by one.
    criteria = StopCriteria(stall_window=WINDOW, stall_growth=0.01, refine_iterations=300, refine_only=True)
    time_left = TimeLeft(criteria)
    for i in range(10, 1001, 10):  # slices close steadily: the open-slice trend gives the stop
        left = time_left.update(record(i, 1.0 + i / 1000, open_slices=max(1, 400 - i // 4)))
    assert time_left.stage_bounds(record(1000, 2.0)) == (0, 30000)
    assert left is not None and left > 1000 / RATE  # not the settle period's end, long past


def test_the_estimate_never_undercuts_the_settle_period_and_keeps_to_the_limit():
    criteria = StopCriteria(stall_window=WINDOW, stall_growth=0.01, refine_iterations=300)
    time_left = TimeLeft(criteria)
    for i in range(10, 1001, 10):  # a coarse stage whose slices close steadily
        left = time_left.update(
            record(i, 1.0 + i / 1000, open_slices=max(1, 40 - i // 25), stage="coarse", coarse_share=0.25)
        )
    assert left is not None
    # ... and at least the full stage's settle period follows, at a quarter of the coarse rate.
    assert left >= 300 / (RATE * 0.25)
    for i in range(1010, 1101, 10):  # the full stage from 1000: every slice closed at once
        left = time_left.update(record(i, 2.0, open_slices=0, coarse_share=0.25))
        assert left >= (1300 - i) / RATE - 1e-9, i
    bounded = TimeLeft(StopCriteria())
    for i in range(10, 501, 10):  # slices close, slowly: far beyond the 600-iteration limit
        left = bounded.update(record(i, 1.0, open_slices=400 - i // 100, max_iterations=600))
    assert left == pytest.approx((600 - 500) / RATE)


def test_the_progress_line_says_elapsed_and_time_left():
    means, stop = stalling_run(noise=0.0)
    stream = io.StringIO()
    line = ProgressLine(stream, interval=0.0, criteria=STALL)
    for i in range(10, 2001, 10):
        line(record(i, means[i // WINDOW * WINDOW]))
    last = stream.getvalue().splitlines()[-1]
    assert "elapsed 0:00:20, about 0:00:" in last and last.endswith(" left"), last


# --------------------------------------------------------------------------- 8. render and check progress


def test_the_exporters_report_progress(packed, tmp_path):
    from exporters.metrics import check_packed_stage
    from exporters.render import render_packed_stage

    calls = []
    render_packed_stage(
        packed, png=tmp_path / "frames", strip=tmp_path / "s.png", size=16, progress=lambda *c: calls.append(c)
    )
    assert [c for c in calls if c[0] == "frames"] == [("frames", k, 12) for k in range(1, 13)]
    assert calls[-1] == ("writing strip", 0, 1)
    calls.clear()
    check_packed_stage(packed, progress=lambda *c: calls.append(c))
    assert calls == [("measuring frames", k, 12) for k in range(1, 13)]


@pytest.mark.parametrize("command, extra", [("render", ["--png", "{tmp}/frames", "--size", "16"]), ("check", [])])
def test_render_and_check_show_progress_unless_quiet(command, extra, packed, tmp_path, capfd, monkeypatch):
    monkeypatch.setattr(progress_module, "LOG_INTERVAL_S", 0.0)  # a line per step, as on a terminal
    argv = [command, packed, *[a.replace("{tmp}", str(tmp_path)) for a in extra]]
    code, _, err = run_main(argv, capfd)
    assert code == 0, err
    assert f"{command}: " in err and "/12" in err, err
    code, _, err = run_main([*argv, "--quiet"], capfd)
    assert code == 0 and err.strip() == "", err


def test_a_short_job_prints_no_work_line_to_a_log():
    stream = io.StringIO()
    line = WorkLine("render", stream)  # not a terminal, default interval: short work stays silent
    for k in range(1, 13):
        line("frames", k, 12)
    line.close()
    assert stream.getvalue() == ""


def test_outputs_in_a_folder_yet_to_be_made_are_fine(packed, tmp_path, capfd):
    code, out, err = run_main(["render", packed, "--gif", tmp_path / "new" / "a.gif", "--size", "16", "--quiet"], capfd)
    assert code == 0, err
    assert os.path.exists(tmp_path / "new" / "a.gif")


def test_pack_writes_a_usdz_package_that_render_and_check_read(packed, tmp_path, capfd):
    # A short pack: the writer's round trip is tests/unit/test_usd_stage.py's; this is the CLI path.
    package = tmp_path / "packed.usdz"
    assert (
        main(["pack", str(packed.parent / "scene.usda"), "-o", str(package), "--max-iterations", "20", "--quiet"]) == 0
    )
    assert main(["check", str(package), "--quiet", "--json", str(tmp_path / "report.json")]) == 0
    assert main(["render", str(package), "--strip", str(tmp_path / "strip.png"), "--size", "32", "--quiet"]) == 0
    assert (tmp_path / "report.json").stat().st_size > 0 and (tmp_path / "strip.png").stat().st_size > 0
    scene = tmp_path / "scene.usdz"
    icons = ROOT / "examples" / "icons"
    argv = ["import-svg", str(icons / "fish.svg"), "--container", str(icons / "heart.svg"), "-o", str(scene)]
    capfd.readouterr()
    assert main(argv) == 2
    assert "writes a .usda, .usdc or .usd file" in capfd.readouterr().err
    assert not scene.exists()
