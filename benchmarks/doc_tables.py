"""Tables that the benchmarks write into the documentation between two marker lines, so that no
figure there is typed by hand: the gallery (examples/make_gallery.py, docs/gallery/index.md) and the
default set (benchmarks.defaults_table, docs/guide/defaults.md)."""

from __future__ import annotations

import os
import re

from apak_scene.atomic import write_text_atomic
from benchmarks.provenance import REPO

GALLERY_PAGE = os.path.join(REPO, "docs", "gallery", "index.md")
DEFAULTS_PAGE = os.path.join(REPO, "docs", "guide", "defaults.md")


def markers(name: str) -> tuple[str, str]:
    """The start and end lines around the table `name` in its page."""
    return f"<!-- {name} table: generated, do not edit -->", f"<!-- {name} table end -->"


def write_table(name: str, body: str, readme: str) -> None:
    """Replace what stands between the `name` markers of `readme` with `body`; SystemExit when the
    markers are missing (the page was edited without them)."""
    start, end = markers(name)
    with open(readme, encoding="utf-8") as f:
        text = f.read()
    if start not in text or end not in text:
        raise SystemExit(f"{readme} has no {name} markers ({start} ... {end})")
    block = f"{start}\n{body.rstrip()}\n{end}"
    text = re.sub(re.escape(start) + ".*?" + re.escape(end), lambda _: block, text, flags=re.S)
    write_text_atomic(readme, text)


def write_beside(json_path: str, body: str) -> None:
    """A benchmark's Markdown table `body` beside its JSON results (same name, .md)."""
    write_text_atomic(os.path.splitext(json_path)[0] + ".md", body)


def write_row_tables(json_path: str, body: str, table: str, page: str, default_json: str) -> None:
    """A benchmark's Markdown table `body`: beside its rows (`write_beside`) and, when the rows are
    the ones kept in the tree (`default_json`), into `page` between the `table` markers."""
    write_beside(json_path, body)
    if json_path == default_json:
        write_table(table, body, page)
