"""Bad and hostile inputs through the real command line: one line on stderr, exit 2, nothing written.

The corpus is tests/data/bad/ (made by tests/data/bad/make_corpus.py); manifest.json names,
for each file, the `apak` command it is given to and a fragment of the error it must end in.
Every case runs `python -m apak.cli` in a subprocess, in an output folder that already
holds a file of the name the command would write, and checks:

* exit status 2, no traceback, and exactly one line on stderr besides Warp's CUDA notice
  (printed by Warp's C++ side when no driver is found), that line being the last;
* the line names the input file, and the prim and attribute where the manifest gives them;
* the output folder is left as it was: no new files, the earlier file not clobbered; and the
  corpus folder gains no files either.

The command lines run in two interpreters (tests/e2e/cli_batch.py; a refused input costs little more
than start-up), all in one fixture.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import apak_scene  # noqa: F401  (registers the schema before pxr opens anything)
from apak_scene.errors import SceneError
from apak_scene.load import load
from apak_scene.svg import read_svg_container, read_svg_element

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("bad_inputs")

HERE = Path(__file__).resolve().parents[1]
BAD = HERE / "data" / "bad"
GOOD = BAD / "good"
MANIFEST = json.loads((BAD / "manifest.json").read_text())
CORPUS_FOLDERS = ("usd", "svg", "mask")
SENTINEL = b"an earlier output that a failed run must not clobber\n"
WARP_NOTICE = "Warp CUDA warning"
TIMEOUT_S = 120


def apak(*args: str) -> list[str]:
    return [sys.executable, "-m", "apak.cli", *args]


def run_apak(argv: list[str], cwd, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run(apak(*argv), cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def stderr_lines(stderr: str) -> list[str]:
    """The lines a user reads, without Warp's driver notice (it cannot be turned off from Python)."""
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith(WARP_NOTICE)]


def the_error_line(result: subprocess.CompletedProcess) -> str:
    """Asserts the one-line error contract and returns the line."""
    where = f"\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"
    assert "Traceback" not in result.stderr, where
    assert result.returncode == 2, f"exit status {result.returncode}" + where
    lines = stderr_lines(result.stderr)
    assert len(lines) == 1, f"{len(lines)} lines on stderr" + where
    assert result.stderr.rstrip().splitlines()[-1] == lines[0], "the error is not the last line" + where
    assert lines[0].startswith("apak: error: "), where
    return lines[0]


def snapshot(folder: Path) -> dict[str, str]:
    """Every file under `folder` (hidden ones too) with a digest of its content."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() or p.is_symlink():
            out[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@dataclass
class Case:
    """One command line to run, with the placeholders {file}, {good} and {out} filled in."""

    name: str
    argv: list[str]
    out: Path
    result: subprocess.CompletedProcess | None = None
    before: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)
    seconds: float = 0.0


def fill(argv: list[str], file: str, out: Path) -> list[str]:
    return [a.replace("{file}", file).replace("{good}", str(GOOD)).replace("{out}", str(out)) for a in argv]


def prepare_out(out: Path) -> None:
    """An output folder already holding what the commands would write."""
    out.mkdir(parents=True, exist_ok=True)
    for name in ("packed.usda", "scene.usda", "strip.png", "anim.gif"):
        (out / name).write_bytes(SENTINEL)


BATCH = Path(__file__).resolve().with_name("cli_batch.py")


def run_cases(cases: list[Case]) -> None:
    """Every case's command line, in two interpreters (tests/e2e/cli_batch.py: each case gets its own
    exit status and its own output on file descriptors 1 and 2), one per core."""
    for case in cases:
        case.before = snapshot(case.out)
    halves = [cases[0::2], cases[1::2]]

    def batch(part: list[Case]) -> None:
        if not part:
            return
        spec = json.dumps([{"argv": c.argv, "cwd": str(c.out)} for c in part])
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        done = subprocess.run(
            [sys.executable, str(BATCH)], input=spec, capture_output=True, text=True, env=env, timeout=TIMEOUT_S * 4
        )
        assert done.returncode == 0, done.stderr
        for case, result in zip(part, json.loads(done.stdout)):
            code, out, err = result["returncode"], result["stdout"], result["stderr"]
            case.result = subprocess.CompletedProcess(case.argv, code, out, err)
            case.seconds = result["seconds"]

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        for f in [pool.submit(batch, part) for part in halves]:
            f.result()
    for case in cases:
        case.after = snapshot(case.out)


# --------------------------------------------------------------------------- the extra command lines


# Output locations that cannot work: a folder that does not exist, and a "folder" that is a
# regular file (as root, permissions do not stop writes, but a file is never a folder).
def output_cases(tmp: Path, packed: Path) -> dict[str, tuple[list[str], str]]:
    """name -> (argv, what the error line must contain)."""
    regular_file = tmp / "a_regular_file"
    regular_file.write_text("not a folder\n")
    missing = tmp / "no_such_folder" / "deeper"
    scene, element, container = str(GOOD / "scene.usda"), str(GOOD / "element.svg"), str(GOOD / "container.svg")
    blocked = str(regular_file)
    cases = {
        "pack-into-missing-folder": (["pack", scene, "-o", f"{missing}/packed.usda", "--quiet"], str(missing)),
        "pack-under-a-file": (["pack", scene, "-o", f"{blocked}/packed.usda", "--quiet"], blocked),
        "import-svg-into-missing-folder": (
            ["import-svg", element, "--container", container, "-o", f"{missing}/scene.usda"],
            str(missing),
        ),
        "import-svg-under-a-file": (
            ["import-svg", element, "--container", container, "-o", f"{blocked}/scene.usda"],
            blocked,
        ),
    }
    for flag in SUBPROCESS_RENDER_FLAGS:
        cases[f"render{flag}-under-a-file"] = (
            ["render", str(packed), flag, f"{blocked}/{RENDER_TARGETS[flag]}", "--size", "16"],
            blocked,
        )
    return cases


RENDER_TARGETS = {
    "--png": "frames",
    "--svg": "svg",
    "--exr": "exr",
    "--gif": "anim.gif",
    "--mp4": "anim.mp4",
    "--strip": "strip.png",
    "--envelopes": "env.glb",
    "--spacetime": "spacetime.png",
}
SUBPROCESS_RENDER_FLAGS = ("--png", "--gif", "--strip")  # the others run in-process, below


# Missing inputs.
def missing_input_cases(tmp: Path) -> dict[str, tuple[list[str], str]]:
    gone = tmp / "gone"
    container = str(GOOD / "container.svg")
    return {
        "validate-missing-scene": (["validate", f"{gone}/scene.usda"], f"{gone}/scene.usda"),
        "stats-missing-scene": (["stats", f"{gone}/scene.usda"], f"{gone}/scene.usda"),
        "pack-missing-scene": (["pack", f"{gone}/scene.usda", "-o", "packed.usda", "--quiet"], f"{gone}/scene.usda"),
        "render-missing-stage": (["render", f"{gone}/packed.usda", "--png", "frames"], f"{gone}/packed.usda"),
        "import-svg-missing-element": (
            ["import-svg", f"{gone}/fish.svg", "--container", container, "-o", "scene.usda"],
            f"{gone}/fish.svg",
        ),
        "import-svg-missing-container": (
            ["import-svg", str(GOOD / "element.svg"), "--container", f"{gone}/tank.svg", "-o", "scene.usda"],
            f"{gone}/tank.svg",
        ),
        "import-svg-missing-mask": (
            ["import-svg", str(GOOD / "element.svg"), "--container", f"{gone}/tank.png", "-o", "scene.usda"],
            f"{gone}/tank.png",
        ),
        "render-a-scene-not-a-packing": (
            ["render", str(GOOD / "scene.usda"), "--png", "frames"],
            str(GOOD / "scene.usda"),
        ),
    }


# Command-line values the CLI must refuse before packing or rendering. These run
# in-process through apak.cli.main: the same code, without a process start each.
# `blocked`: a path the test makes a regular file, for the checkpoint folder that cannot be one.
def override_cases(packed: Path, blocked: Path) -> dict[str, tuple[list[str], str]]:
    scene = str(GOOD / "scene.usda")
    pack = ["pack", scene, "-o", "packed.usda", "--quiet"]
    return {
        "pack--slices-0": ([*pack, "--slices", "0"], "slices"),
        "pack--frames-0": ([*pack, "--frames", "0"], "frames"),
        "pack--seed-negative": ([*pack, "--seed", "-1"], "seed"),
        "pack--max-iterations-0": ([*pack, "--max-iterations", "0"], "iterations"),
        "pack--checkpoint-every-negative": ([*pack, "--checkpoint-every", "-1"], "checkpoint"),
        "pack--device-unknown": ([*pack, "--device", "tpu"], "tpu"),
        "pack--checkpoint-under-a-file": (
            [*pack, "--checkpoint", f"{blocked}/c.npz", "--checkpoint-every", "5"],
            str(blocked),
        ),
        "render--size-0": (["render", str(packed), "--strip", "strip.png", "--size", "0"], "size"),
        "render--frames-0": (["render", str(packed), "--gif", "anim.gif", "--frames", "0", "--size", "16"], "frames"),
        "render--strip-unknown-extension": (
            ["render", str(packed), "--strip", "strip.txt", "--size", "16"],
            "strip.txt",
        ),
    }


# The cases by name, for the parameters (the paths only go into the command lines).
BAD_VALUES = tuple(override_cases(Path("packed.usda"), Path("a_regular_file")))


# --------------------------------------------------------------------------- the fixture


@pytest.fixture(scope="module")
def cli(tmp_path_factory):
    """Runs every case once, concurrently; returns {name: Case}."""
    tmp = tmp_path_factory.mktemp("bad_inputs")
    corpus_before = snapshot(BAD)

    # A small packed stage for the render cases.
    packed_dir = tmp / "packed"
    packed_dir.mkdir()
    packed = packed_dir / "packed.usda"
    r = run_apak(["pack", str(GOOD / "scene.usda"), "-o", str(packed), "--quiet"], cwd=packed_dir)
    assert r.returncode == 0 and packed.exists(), r.stderr

    cases: dict[str, Case] = {}
    for rel, entry in MANIFEST.items():
        out = tmp / "out" / rel.replace("/", "__")
        prepare_out(out)
        cases[rel] = Case(rel, fill(entry["command"], str(BAD / rel), out), out)
    extra = {**output_cases(tmp, packed), **missing_input_cases(tmp)}
    for name, (argv, _) in extra.items():
        out = tmp / "out" / name
        prepare_out(out)
        cases[name] = Case(name, argv, out)
    good = {
        "validate-good-scene": ["validate", str(GOOD / "scene.usda")],
        "validate-reference-to-parent-folder": [
            "validate",
            str(GOOD / "nested" / "scene_referencing_parent_folder.usda"),
        ],
        "import-svg-good-mask": [
            "import-svg",
            str(GOOD / "element.svg"),
            "--container",
            str(GOOD / "mask.png"),
            "-o",
            "scene.usda",
        ],
    }
    for name, argv in good.items():
        out = tmp / "out" / name
        out.mkdir(parents=True)
        cases[name] = Case(name, argv, out)
    run_cases(list(cases.values()))
    assert snapshot(BAD) == corpus_before, "files appeared or changed in the corpus folder"
    cases["_expect"] = {name: fragment for name, (_, fragment) in extra.items()}
    cases["_packed"] = packed
    return cases


# --------------------------------------------------------------------------- the corpus


def test_manifest_names_every_corpus_file():
    on_disk = {str(p.relative_to(BAD)) for d in CORPUS_FOLDERS for p in (BAD / d).rglob("*") if p.is_file()}
    assert on_disk == set(MANIFEST)
    for rel, entry in MANIFEST.items():
        assert entry["command"][0] in ("validate", "stats", "pack", "import-svg", "render"), rel
        assert "{file}" in entry["command"], rel
        assert entry["expect"], rel
    assert all((BAD / rel).stat().st_size <= 16 * 1024 for rel in MANIFEST), "corpus files are meant to be small"


@pytest.mark.parametrize("rel", sorted(MANIFEST))
def test_bad_input(cli, rel):
    case, entry = cli[rel], MANIFEST[rel]
    line = the_error_line(case.result)
    assert entry["expect"] in line, line
    assert str(BAD / rel) in line, f"the line does not name the file: {line}"
    if "prim" in entry:
        assert f": {entry['prim']}:" in line or f" {entry['prim']}: " in line, line
    if "attribute" in entry:
        assert f": {entry['attribute']}:" in line, line
    assert case.after == case.before, "the output folder changed"


def test_bad_inputs_are_refused_quickly(cli):
    # Start-up dominates; nothing in the corpus may make the CLI work for long (a bomb would).
    slow = {rel: round(cli[rel].seconds, 1) for rel in MANIFEST if cli[rel].seconds > 60}
    assert not slow


# --------------------------------------------------------------------------- outputs and missing inputs


@pytest.mark.parametrize(
    "name",
    [
        "pack-into-missing-folder",
        "pack-under-a-file",
        "import-svg-into-missing-folder",
        "import-svg-under-a-file",
        *[f"render{f}-under-a-file" for f in SUBPROCESS_RENDER_FLAGS],
    ],
)
def test_unwritable_output(cli, name):
    case = cli[name]
    line = the_error_line(case.result)
    assert cli["_expect"][name] in line, line
    assert case.after == case.before


@pytest.mark.parametrize(
    "name",
    [
        "validate-missing-scene",
        "stats-missing-scene",
        "pack-missing-scene",
        "render-missing-stage",
        "import-svg-missing-element",
        "import-svg-missing-container",
        "import-svg-missing-mask",
        "render-a-scene-not-a-packing",
    ],
)
def test_missing_or_wrong_input(cli, name):
    case = cli[name]
    line = the_error_line(case.result)
    assert cli["_expect"][name] in line, line
    assert case.after == case.before


def run_main(argv: list[str], cwd: Path, capfd) -> tuple[int, str]:
    """apak.cli.main in this process: (exit status, stderr). An exception escaping main
    is what a user would see as a traceback, so it fails the calling test."""
    from apak import cli as apak_cli

    capfd.readouterr()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        code = apak_cli.main(argv)
    finally:
        os.chdir(old)
    return code, capfd.readouterr().err


def the_error_line_in_process(code: int, err: str) -> str:
    lines = stderr_lines(err)
    assert code == 2, f"exit status {code}; stderr: {err}"
    assert len(lines) == 1, err
    assert lines[0].startswith("apak: error: "), err
    return lines[0]


@pytest.mark.parametrize("flag", sorted(RENDER_TARGETS))
def test_render_output_under_a_regular_file(cli, flag, tmp_path, capfd):
    blocked = tmp_path / "a_regular_file"
    blocked.write_text("not a folder\n")
    before = snapshot(tmp_path)
    code, err = run_main(
        ["render", str(cli["_packed"]), flag, f"{blocked}/{RENDER_TARGETS[flag]}", "--size", "16"], tmp_path, capfd
    )
    line = the_error_line_in_process(code, err)
    assert str(blocked) in line, line
    assert snapshot(tmp_path) == before


def test_render_creates_a_missing_output_folder(cli, tmp_path, capfd):
    # Unlike pack and import-svg (whose -o names a file in an existing folder), render's outputs
    # are created with their folders.
    target = tmp_path / "not" / "yet" / "strip.png"
    code, err = run_main(["render", str(cli["_packed"]), "--strip", str(target), "--size", "16"], tmp_path, capfd)
    assert code == 0, err
    assert target.exists()


@pytest.mark.parametrize("flag, value", [("--slices", "100000000"), ("--frames", "1000000000")])
def test_huge_command_line_counts_are_refused_before_allocating(tmp_path, capfd, flag, value):
    import resource

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    code, err = run_main(
        ["pack", str(GOOD / "scene.usda"), "-o", "packed.usda", "--quiet", flag, value], tmp_path, capfd
    )
    line = the_error_line_in_process(code, err)
    assert "would need about" in line and ("GiB" in line or "MiB" in line), line
    assert time.perf_counter() - start < 30
    grown_mib = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mib < 512, f"the peak memory grew by {grown_mib:.0f} MiB before refusing"
    assert not (tmp_path / "packed.usda").exists()


@pytest.mark.parametrize("name", BAD_VALUES)
def test_bad_command_line_value(cli, name, request, tmp_path, capfd):
    blocked = tmp_path / "a_regular_file"
    blocked.write_text("not a folder\n")
    argv, fragment = override_cases(cli["_packed"], blocked)[name]
    prepare_out(tmp_path)
    before = snapshot(tmp_path)
    code, err = run_main(argv, tmp_path, capfd)
    line = the_error_line_in_process(code, err)
    assert fragment in line, line
    assert snapshot(tmp_path) == before


def test_good_inputs_still_pass(cli):
    for name in ("validate-good-scene", "validate-reference-to-parent-folder", "import-svg-good-mask"):
        r = cli[name].result
        assert r.returncode == 0, f"{name}: {r.stderr}"
        assert "Traceback" not in r.stderr
    assert (cli["import-svg-good-mask"].out / "scene.usda").exists()


# --------------------------------------------------------------------------- hostile input, in depth


def _entity_svg(system_id: str, parameter: bool = False) -> str:
    decl = f'<!ENTITY % leak SYSTEM "{system_id}">\n  %leak;' if parameter else f'<!ENTITY leak SYSTEM "{system_id}">'
    use = "" if parameter else "<text>&leak;</text>"
    return (
        '<?xml version="1.0"?>\n<!DOCTYPE svg [\n  ' + decl + "\n]>\n"
        '<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">'
        + use
        + '<path d="M10 10 L90 10 L90 90 Z"/></svg>\n'
    )


def test_external_entity_does_not_read_the_file(tmp_path):
    token = "SECRET-" + hashlib.sha256(str(tmp_path).encode()).hexdigest()[:16]
    secret = tmp_path / "secret.txt"
    secret.write_text(token + "\n")
    # A named pipe blocks whoever opens it for reading: a parser that fetches it hangs here.
    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    out = tmp_path / "out"
    out.mkdir()
    svgs = {
        "file-uri.svg": _entity_svg(secret.as_uri()),
        "relative.svg": _entity_svg("secret.txt"),
        "parameter.svg": _entity_svg(secret.as_uri(), parameter=True),
        "pipe.svg": _entity_svg(pipe.as_uri()),
    }
    for name, text in svgs.items():
        (tmp_path / name).write_text(text)
    cases = [
        Case(
            name,
            [
                "import-svg",
                str(tmp_path / name),
                "--container",
                str(GOOD / "container.svg"),
                "-o",
                str(out / f"{name}.usda"),
            ],
            out,
        )
        for name in svgs
    ]
    run_cases(cases)
    for case in cases:
        line = the_error_line(case.result)
        assert "external XML entity" in line, line
        assert token not in case.result.stdout + case.result.stderr
    assert not list(out.iterdir()), "nothing may be written"
    for name in svgs:
        for reader in (read_svg_element, read_svg_container):
            with pytest.raises(SceneError) as info:
                reader(tmp_path / name)
            assert token not in str(info.value)


def test_external_dtd_is_not_fetched(tmp_path):
    # <!DOCTYPE svg SYSTEM "..."> is common in exported SVGs: accepted, and the DTD never read.
    pipe = tmp_path / "pipe.dtd"
    os.mkfifo(pipe)
    token = "SECRET-DTD-CONTENT"
    (tmp_path / "secret.dtd").write_text(f'<!ENTITY leak "{token}">\n')
    for target in (pipe.as_uri(), "secret.dtd"):
        svg = tmp_path / "drawing.svg"
        svg.write_text(
            f'<?xml version="1.0"?>\n<!DOCTYPE svg SYSTEM "{target}">\n'
            '<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">'
            '<path d="M10 10 L90 10 L90 90 Z"/></svg>\n'
        )
        element = read_svg_element(svg)  # returns at once: the pipe would block a fetch
        assert len(element.paths) == 1


def _billion_laughs(levels: int = 10, fanout: int = 10) -> str:
    lines = ['<!ENTITY lol0 "lol">']
    for i in range(1, levels):
        lines.append(f'<!ENTITY lol{i} "' + f"&lol{i - 1};" * fanout + '">')
    return (
        '<?xml version="1.0"?>\n<!DOCTYPE svg [\n' + "\n".join(lines) + "\n]>\n"
        f'<svg xmlns="http://www.w3.org/2000/svg"><text>&lol{levels - 1};</text>'
        '<path d="M10 10 L90 10 L90 90 Z"/></svg>\n'
    )


def test_entity_bomb_is_refused_in_under_a_second(tmp_path):
    bombs = {
        "billion_laughs.svg": _billion_laughs(),
        # Quadratic blow-up: one large entity referenced many times, no nesting.
        "quadratic.svg": (
            '<?xml version="1.0"?>\n<!DOCTYPE svg [<!ENTITY a "' + "x" * 50_000 + '">]>\n'
            '<svg xmlns="http://www.w3.org/2000/svg"><text>' + "&a;" * 20_000 + "</text></svg>\n"
        ),
    }
    for name, text in bombs.items():
        path = tmp_path / name
        path.write_text(text)
        start = time.perf_counter()
        with pytest.raises(SceneError, match="entity expansion is not allowed"):
            read_svg_element(path)
        elapsed = time.perf_counter() - start
        assert elapsed < 1.0, f"{name} took {elapsed:.2f} s to refuse"


def test_use_bomb_is_refused_in_under_a_second():
    # The same attack with SVG's own <use>: 10^8 shapes from 9 nested groups.
    start = time.perf_counter()
    with pytest.raises(SceneError, match="once <use> references are expanded"):
        read_svg_element(BAD / "svg" / "use_bomb.svg")
    assert time.perf_counter() - start < 1.0


def test_scene_referencing_a_file_outside_its_folder_loads():
    scene = load(GOOD / "nested" / "scene_referencing_parent_folder.usda")
    (element,) = scene.library
    assert element.name == "Square"
    assert len(element.paths) == 1 and len(element.paths[0].rest_loops[0]) == 4


def test_scene_written_with_a_library_in_a_sibling_folder_loads(tmp_path):
    from apak_scene.author import write_library, write_scene

    base = load(GOOD / "scene.usda")
    (tmp_path / "libraries").mkdir()
    (tmp_path / "scenes").mkdir()
    lib = write_library(base.library, tmp_path / "libraries" / "shapes.usda")
    path = write_scene(base, tmp_path / "scenes" / "scene.usda", library_file=os.path.relpath(lib, tmp_path / "scenes"))
    assert "../libraries/shapes.usda" in Path(path).read_text()
    again = load(path)
    assert [e.name for e in again.library] == [e.name for e in base.library]
