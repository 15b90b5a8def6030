"""Faults during a run: a signal, a diverging step, a full disk or a vanished folder at write time.

* SIGTERM to a running `apak pack` writes a checkpoint and exits 130 with one line and no
  traceback; `--resume` from it ends in the packing an uninterrupted run gives, bit for bit.
* A NaN injected into the state (Solver.step monkeypatched) is rolled back and the run goes on
  at half the time step (seen through the progress callback); a run that keeps diverging
  stops with one line and keeps the last good state in the checkpoint.
* ENOSPC while writing the packed stage, or the output folder removed before the write: one
  line naming the output, no partial file, and the checkpoint kept.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scenes import small_scene

import apak_scene  # noqa: F401  (registers the schema)
from apak_scene.author import write_scene

WARP_NOTICE = "Warp CUDA warning"


def user_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith(WARP_NOTICE)]


def apak(*args) -> list[str]:
    return [sys.executable, "-m", "apak.cli", *map(str, args)]


def running_scene():
    """Small, and kept from stopping on its own: the stop distance is 0 and growth is slow, so a
    run ends exactly at --max-iterations."""
    return small_scene(count=3, slices=8, guided=True, stop_distance=0.0, growth_rate=0.05)


def outline_samples(path: Path) -> dict[str, list[np.ndarray]]:
    """The packed stage's Outline and Fill points at every time code, by prim path."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(path))
    out = {}
    for prim in stage.Traverse():
        if prim.GetName() in ("Outline", "Fill"):
            attr = prim.GetAttribute("points")
            out[str(prim.GetPath())] = [np.array(attr.Get(c)) for c in attr.GetTimeSamples()]
    return out


# --------------------------------------------------------------------------- SIGTERM and resume


def test_sigterm_writes_a_checkpoint_and_resume_is_bit_identical(tmp_path):
    scene_path = write_scene(running_scene(), tmp_path / "scene.usda")
    interrupted = tmp_path / "interrupted.usda"
    checkpoint = Path(str(interrupted) + ".checkpoint.npz")  # the documented default
    proc = subprocess.Popen(
        apak("pack", scene_path, "-o", interrupted, "--quiet", "--max-iterations", 10**7, "--checkpoint-every", 50),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120  # the first run on a machine compiles the kernels
        while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        assert checkpoint.exists(), "no checkpoint appeared"
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert "Traceback" not in stderr, stderr
    assert proc.returncode == 130, stderr
    lines = user_lines(stderr)
    assert len(lines) == 1 and lines[0].startswith("apak: interrupted at iteration"), stderr
    assert f"--resume {checkpoint}" in lines[0]
    assert not interrupted.exists(), "an interrupted run must not write the packed stage"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "temporary files left behind"

    with np.load(checkpoint) as cp:
        stopped_at = int(cp["iteration"])
    assert stopped_at >= 50
    total = stopped_at + 200
    reference, resumed = tmp_path / "reference.usda", tmp_path / "resumed.usda"
    runs = [
        subprocess.Popen(
            apak("pack", scene_path, "-o", reference, "--quiet", "--max-iterations", total),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        ),
        subprocess.Popen(
            apak("pack", scene_path, "-o", resumed, "--quiet", "--max-iterations", total, "--resume", checkpoint),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        ),
    ]
    for run in runs:
        _, err = run.communicate(timeout=300)
        assert run.returncode == 0, err
    a, b = outline_samples(reference), outline_samples(resumed)
    assert a.keys() == b.keys() and a
    for prim, samples in a.items():
        assert len(samples) == len(b[prim])
        for x, y in zip(samples, b[prim]):
            assert np.array_equal(x, y), f"{prim} differs after resume"

    from pxr import Usd

    for path in (reference, resumed):
        stage = Usd.Stage.Open(str(path))
        data = stage.GetPrimAtPath("/Packing").GetCustomData()
        assert data.get("iterations") == total


# --------------------------------------------------------------------------- NaN and rollback


def poison_step(monkeypatch, at_steps):
    """Solver.step that, right after the steps numbered in `at_steps` (1-based, counting every
    call, retries included), writes NaN into one vertex position."""
    import solver.run.step as solver_module

    original = solver_module.Solver.step
    calls = {"n": 0}

    def step(self, state, dt):
        original(self, state, dt)
        calls["n"] += 1
        if at_steps(calls["n"]):
            p = state.positions.numpy().copy()
            p[5] = np.nan
            state.positions.assign(p)

    monkeypatch.setattr(solver_module.Solver, "step", step)
    return calls


def test_nan_is_rolled_back_and_the_time_step_halved(monkeypatch):
    from solver.run.loop import pack

    scene = running_scene()
    poison_step(monkeypatch, lambda n: n == 25)
    seen = []
    packing = pack(scene, max_iterations=120, progress=lambda p: seen.append((p.iteration, p.timestep)))
    dt = scene.options.timestep
    assert seen[:2] == [(10, dt), (20, dt)]
    # Diverged at the check after step 25 (iteration 30): back to iteration 20, at dt / 2.
    assert seen[2] == (30, dt / 2)
    assert all(t == dt / 2 for _, t in seen[2:])
    assert [i for i, _ in seen] == list(range(10, 121, 10))
    assert packing.iterations == 120 and packing.stop_reason == "max-iterations"
    for e in packing.elements:
        assert np.all(np.isfinite(e.slice_vertices))


def test_nan_at_a_check_iteration_is_rolled_back_too(monkeypatch):
    from solver.run.loop import pack

    scene = running_scene()
    poison_step(monkeypatch, lambda n: n == 30)
    seen = []
    packing = pack(scene, max_iterations=120, progress=lambda p: seen.append((p.iteration, p.timestep)))
    assert packing.stop_reason == "max-iterations"
    assert seen[-1][1] == scene.options.timestep / 2


def test_a_run_that_keeps_diverging_stops_and_keeps_the_last_good_checkpoint(monkeypatch, tmp_path, capfd):
    from apak import cli

    scene_path = write_scene(running_scene(), tmp_path / "scene.usda")
    poison_step(monkeypatch, lambda n: n > 25)  # every step from the 26th on
    out = tmp_path / "packed.usda"
    checkpoint = tmp_path / "run.npz"
    capfd.readouterr()
    code = cli.main(
        ["pack", str(scene_path), "-o", str(out), "--quiet", "--max-iterations", "200", "--checkpoint", str(checkpoint)]
    )
    err = capfd.readouterr().err
    assert code == 2, err
    (line,) = user_lines(err)
    assert "diverged" in line and str(checkpoint) in line, line
    assert not out.exists()
    with np.load(checkpoint) as cp:
        assert int(cp["iteration"]) == 20  # the last check before the first NaN
        assert np.all(np.isfinite(cp["positions"])) and np.all(np.isfinite(cp["velocities"]))
        assert float(cp["timestep"]) < running_scene().options.timestep


# --------------------------------------------------------------------------- writing fails


class _OsWithFullDisk:
    """Stands in for the `os` module of apak_scene.atomic: renaming a finished USD file into place
    fails (the disk is full); other files, the checkpoint among them, are written as usual."""

    def __getattr__(self, name):
        return getattr(os, name)

    @staticmethod
    def replace(src, dst):
        if str(dst).endswith(".usda"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(dst))
        os.replace(src, dst)


def _pack_args(scene_path, out, checkpoint, *extra):
    return [
        "pack",
        str(scene_path),
        "-o",
        str(out),
        "--quiet",
        "--max-iterations",
        "60",
        "--checkpoint",
        str(checkpoint),
        *extra,
    ]


def test_full_disk_at_write_time(monkeypatch, tmp_path, capfd):
    from apak import cli
    from apak_scene import atomic

    scene_path = write_scene(running_scene(), tmp_path / "scene.usda")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "packed.usda"
    out.write_text("an earlier packing\n")
    checkpoint = tmp_path / "run.npz"
    monkeypatch.setattr(atomic, "os", _OsWithFullDisk())
    capfd.readouterr()
    code = cli.main(_pack_args(scene_path, out, checkpoint, "--checkpoint-every", "20"))
    err = capfd.readouterr().err
    assert code == 2, err
    (line,) = user_lines(err)
    assert str(out) in line and "No space left on device" in line, line
    assert out.read_text() == "an earlier packing\n", "the earlier file was clobbered"
    assert sorted(p.name for p in out_dir.iterdir()) == ["packed.usda"], "a temporary file was left behind"
    with np.load(checkpoint) as cp:
        assert int(cp["iteration"]) == 60


def test_output_folder_removed_before_the_write(monkeypatch, tmp_path, capfd):
    import exporters.usd_stage as usd_stage
    from apak import cli

    scene_path = write_scene(running_scene(), tmp_path / "scene.usda")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "packed.usda"
    checkpoint = tmp_path / "run.npz"
    real_write = usd_stage.write_packed_stage

    def vanish_then_write(*args, **kwargs):
        shutil.rmtree(out_dir)
        return real_write(*args, **kwargs)

    monkeypatch.setattr(usd_stage, "write_packed_stage", vanish_then_write)
    capfd.readouterr()
    code = cli.main(_pack_args(scene_path, out, checkpoint, "--checkpoint-every", "20"))
    err = capfd.readouterr().err
    assert code == 2, err
    (line,) = user_lines(err)
    assert str(out) in line and "does not exist" in line, line
    assert not out_dir.exists()
    assert checkpoint.exists()


def test_full_disk_keeps_the_finished_run_for_resume(monkeypatch, tmp_path, capfd):
    from apak import cli
    from apak_scene import atomic

    scene_path = write_scene(running_scene(), tmp_path / "scene.usda")
    out = tmp_path / "packed.usda"
    checkpoint = tmp_path / "run.npz"
    monkeypatch.setattr(atomic, "os", _OsWithFullDisk())
    capfd.readouterr()
    code = cli.main(_pack_args(scene_path, out, checkpoint))
    err = capfd.readouterr().err
    assert code == 2, err
    (line,) = user_lines(err)
    assert f"--resume {checkpoint}" in line, line
    with np.load(checkpoint) as cp:
        assert int(cp["iteration"]) == 60


def test_full_disk_while_writing_a_checkpoint(monkeypatch, tmp_path, capfd):
    import solver.run.checkpoint as checkpoint_module
    from apak import cli

    scene_path = write_scene(running_scene(), tmp_path / "scene.usda")
    out = tmp_path / "packed.usda"
    checkpoint = tmp_path / "run.npz"

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(checkpoint_module.np, "savez", full)
    capfd.readouterr()
    try:
        code = cli.main(_pack_args(scene_path, out, checkpoint, "--checkpoint-every", "20"))
    finally:
        monkeypatch.undo()
    err = capfd.readouterr().err
    assert code == 2, err
    (line,) = user_lines(err)
    assert str(checkpoint) in line and "No space left on device" in line, line
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".apak-checkpoint-")]
