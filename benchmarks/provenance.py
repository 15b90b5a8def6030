"""What a benchmark number was measured on: machine, device, Warp version, the solver's code and the load."""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def solver_digest(folder: str | None = None) -> str:
    """sha256 of every .py file under solver/ (its sub-packages too) as they are on disk, by path
    relative to it: the solver changes under the benchmarks, so say which one ran."""
    h = hashlib.sha256()
    folder = folder or os.path.join(REPO, "solver")
    for root, dirs, names in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(names):
            if name.endswith(".py"):
                path = os.path.join(root, name)
                with open(path, "rb") as f:
                    h.update(os.path.relpath(path, folder).encode() + b"\0" + f.read())
    return h.hexdigest()[:16]


def machine(device: str) -> dict:
    info = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "device": device,
    }
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import importlib.metadata as md

        info["warp"] = md.version("warp-lang")
    except Exception:
        pass
    try:
        info["load_average"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    info["git_head"] = _git("rev-parse", "--short", "HEAD")
    info["git_commit"] = _git("rev-parse", "HEAD")
    # Whether what packs differs from the commit named: the solver and the scene reader.
    info["solver_modified"] = bool(_git("status", "--porcelain", "--", "solver", "apak_scene"))
    info["solver_digest"] = solver_digest()
    return info


def row_provenance(device: str = "cpu") -> dict:
    """What a row of packed figures carries of where it was measured: the commit, whether the
    solver or scene reader differed from it, and the machine."""
    about = machine(device)
    return {
        "commit": about["git_commit"],
        "solver_modified": about["solver_modified"],
        "machine": {k: about.get(k) for k in ("cpu", "cpus", "device", "warp")},
    }
