"""The documentation site: its generated pages match the code, it builds in strict mode, every schema
attribute and every `apak` subcommand appears in it, every image it shows exists, and the getting
started page's commands run as written."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS))

import generate  # noqa: E402  (docs/generate.py)

# One worker builds the site once for all of its checks.
pytestmark = pytest.mark.xdist_group("docs")


def test_generated_pages_match_the_code():
    assert (DOCS / "reference" / "scene.md").read_text() == generate.scene_reference()
    assert (DOCS / "reference" / "cli.md").read_text() == generate.cli_reference()


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return out


def site_text(site: Path) -> str:
    return "\n".join(p.read_text(encoding="utf-8") for p in site.rglob("*.html"))


def test_every_schema_attribute_appears_in_the_site(site):
    from pxr import Usd

    import apak_scene  # noqa: F401  (registers the schema)

    text = site_text(site)
    registry = Usd.SchemaRegistry()
    names = [n for s in generate.SCHEMAS for n in registry.FindAppliedAPIPrimDefinition(s).GetPropertyNames()]
    assert len(names) > 50
    assert [n for n in names if n not in text] == []


def test_every_subcommand_and_flag_appears_in_the_site(site):
    from apak.cli import build_parser

    text = site_text(site)
    commands = generate.subcommands(build_parser())
    assert {"pack", "render", "check", "import-svg", "demo"} <= set(commands)
    missing = [f"apak {name}" for name in commands if f"apak {name}" not in text]
    flags = {flag for sub in commands.values() for action in sub._actions for flag in action.option_strings}
    missing += [flag for flag in flags if flag not in text]
    assert missing == []


class Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.sources: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.sources += [value for name, value in attrs if name == "src"]


def test_every_image_the_site_shows_exists(site):
    shown = 0
    for page in site.rglob("*.html"):
        parser = Images()
        parser.feed(page.read_text(encoding="utf-8"))
        for source in parser.sources:
            if source.startswith(("http:", "https:", "data:")):
                continue
            shown += 1
            assert (page.parent / source.split("#")[0]).resolve().is_file(), f"{page.relative_to(site)}: {source}"
    assert shown >= 5  # the demo strip, the spacetime view, the mesh strip, the plot, the gallery


def console_commands(page: Path) -> list[list[str]]:
    """The `$ ` lines of the page's ```console blocks, split as a shell would."""
    blocks = re.findall(r"```console\n(.*?)```", page.read_text(encoding="utf-8"), re.S)
    return [shlex.split(line[2:]) for block in blocks for line in block.splitlines() if line.startswith("$ ")]


def test_every_command_of_getting_started_runs(tmp_path):
    commands = console_commands(DOCS / "getting-started.md")
    assert [c[:2] for c in commands] == [
        ["apak", "import-svg"],
        ["apak", "validate"],
        ["apak", "pack"],
        ["apak", "check"],
        ["apak", "render"],
        ["apak", "import-lottie"],
    ]
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    for command in commands:
        result = subprocess.run(
            [sys.executable, "-m", "apak.cli", *command[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300
        )
        assert result.returncode == 0, f"{shlex.join(command)}\n{result.stdout}\n{result.stderr}"
    outputs = ("my_scene.usda", "my_packed.usda", "my_loop.gif", "my_loop.json", "my_loop.svg", "my_lottie_scene.usda")
    for name in outputs:
        assert (tmp_path / name).stat().st_size > 0, name


def test_the_dependencies_paragraph_names_every_dependency():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = project["dependencies"] + project["optional-dependencies"]["test"]
    names = [re.split(r"[<>=\[ ]", spec)[0] for spec in wanted]
    text = (DOCS / "architecture.md").read_text().split("## Dependencies", 1)[1].lower()
    assert [n for n in names if n.lower() not in text] == []
