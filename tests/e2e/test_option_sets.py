"""Options from the command line: `--set NAME=VALUE` on pack, stats and import-svg, and `--preset`."""

from __future__ import annotations

from pathlib import Path

import pytest
from scenes import small_scene

from apak.cli import main
from apak.option_sets import PRESETS, parse_overrides, preset_overrides
from apak_scene.author import write_scene
from apak_scene.errors import SceneError
from apak_scene.load import load
from apak_scene.scene import Options

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("option_sets")

ROOT = Path(__file__).resolve().parents[2]
ICONS = ROOT / "examples" / "icons"


def run_main(argv, capfd) -> tuple[int, str, str]:
    capfd.readouterr()
    code = main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return code, out, err


def test_parse_overrides_takes_schema_names_with_their_types():
    assert parse_overrides(["growthRate=0.2", "apak:force:kBoundary=40", "slices=16", "loop=off"]) == {
        "growth_rate": 0.2,
        "k_boundary": 40.0,
        "slices": 16,
        "loop": False,
    }
    assert parse_overrides(None) == {}


@pytest.mark.parametrize(
    "texts, message",
    [
        (["grwthRate=0.2"], "did you mean growthRate?"),
        (["slices=1.5"], "'1.5' is not an integer"),
        (["growthRate=1,2"], "a list of values is for apak sweep"),
        (["slices=8", "slices=9"], "given twice"),
        (["growthRate"], "expected NAME=V1,V2,..."),
    ],
)
def test_parse_overrides_rejects_bad_names_and_values(texts, message):
    with pytest.raises(SceneError, match=message.replace("?", r"\?").replace(".", r"\.")):
        parse_overrides(texts)


def test_draft_preset_never_asks_for_more_slices_than_the_scene_has():
    assert preset_overrides("draft", Options(slices=100))["slices"] == PRESETS["draft"]["slices"]
    assert preset_overrides("draft", Options(slices=4))["slices"] == 4
    assert preset_overrides("final", Options()) == {}
    with pytest.raises(SceneError, match="not a preset"):
        preset_overrides("fast", Options())


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("sets")
    return Path(write_scene(small_scene(count=2, slices=6, frames=8, max_iterations=40), folder / "scene.usda"))


def test_pack_set_reaches_the_packing_and_leaves_the_scene_file_alone(scene_file, tmp_path, capfd):
    before = scene_file.read_bytes()
    out = tmp_path / "packed.usda"
    code, _, err = run_main(
        ["pack", scene_file, "-o", out, "--quiet", "--set", "maxIterations=7", "--set", "kBoundary=12.5"], capfd
    )
    assert code == 0, err
    text = out.read_text()
    assert "int iterations = 7" in text  # the run stopped at the --set limit, not the file's 40
    assert scene_file.read_bytes() == before


def test_pack_bad_set_is_one_line_and_writes_nothing(scene_file, tmp_path, capfd):
    out = tmp_path / "packed.usda"
    code, _, err = run_main(["pack", scene_file, "-o", out, "--set", "growthRate=-1"], capfd)
    assert code == 2
    assert err.strip().splitlines() == [
        f"apak: error: {scene_file}: /Scene: apak:option:growthRate: must be >= 0, got -1.0"
    ]
    assert not out.exists() and not Path(str(out) + ".checkpoint.npz").exists()


def test_draft_preset_packs_at_eight_slices_or_fewer_and_set_wins(scene_file, tmp_path, capfd):
    out = tmp_path / "draft.usda"
    code, _, err = run_main(
        ["pack", scene_file, "-o", out, "--quiet", "--preset", "draft", "--set", "maxIterations=5"], capfd
    )
    assert code == 0, err
    text = out.read_text()
    assert "int iterations = 5" in text  # --set over the preset's 400
    assert "int slices = 6" in text  # the scene's 6, not the preset's 8


def test_stats_set_changes_the_model_sizes(scene_file, capfd):
    _, plain, _ = run_main(["stats", scene_file, "--json"], capfd)
    _, more, _ = run_main(
        [
            "stats",
            scene_file,
            "--json",
            "--set",
            "boundarySamples=28",
            "--set",
            "autoBoundarySamples=off",
            "--set",
            "boundarySampling=even",
        ],
        capfd,
    )
    assert '"boundary_vertices"' in plain and plain != more


def test_import_svg_authors_the_set_options(tmp_path, capfd):
    out = tmp_path / "icons.usda"
    code, _, err = run_main(
        [
            "import-svg",
            ICONS / "bee.svg",
            ICONS / "owl.svg",
            "--container",
            ICONS / "heart.svg",
            "-o",
            out,
            "--set",
            "elementCount=12",
            "--set",
            "slices=20",
        ],
        capfd,
    )
    assert code == 0, err
    options = load(str(out)).options
    assert (options.element_count, options.slices) == (12, 20)
    assert options.growth_rate == Options().growth_rate  # the rest at the schema's defaults


def test_import_svg_bad_set_fails_before_writing(tmp_path, capfd):
    out = tmp_path / "icons.usda"
    code, _, err = run_main(
        ["import-svg", ICONS / "bee.svg", "--container", ICONS / "heart.svg", "-o", out, "--set", "slices=0"], capfd
    )
    assert code == 2 and "apak:option:slices: must be >= 1" in err and "Traceback" not in err
    assert not out.exists()
