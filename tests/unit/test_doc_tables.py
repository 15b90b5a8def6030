"""benchmarks.doc_tables: generated tables between their markers, beside their rows and in a page."""

import pytest

from benchmarks.doc_tables import markers, write_row_tables, write_table


def _page(tmp_path, name="demo"):
    start, end = markers(name)
    page = tmp_path / "page.md"
    page.write_text(f"# Page\n\nbefore\n{start}\nold table\n{end}\nafter\n")
    return page


def test_a_table_replaces_only_what_stands_between_its_markers(tmp_path):
    page = _page(tmp_path)
    write_table("demo", "| a |\n|---|\n| 1 |\n", str(page))
    start, end = markers("demo")
    assert page.read_text() == f"# Page\n\nbefore\n{start}\n| a |\n|---|\n| 1 |\n{end}\nafter\n"


def test_a_page_without_the_markers_is_refused(tmp_path):
    page = _page(tmp_path, name="other")
    with pytest.raises(SystemExit, match="has no demo markers"):
        write_table("demo", "| a |", str(page))


def test_rows_kept_elsewhere_leave_the_page_alone(tmp_path):
    page = _page(tmp_path)
    before = page.read_text()
    kept, elsewhere = tmp_path / "kept.json", tmp_path / "trial.json"
    write_row_tables(str(elsewhere), "| trial |\n", "demo", str(page), str(kept))
    assert (tmp_path / "trial.md").read_text() == "| trial |\n" and page.read_text() == before
    write_row_tables(str(kept), "| kept |\n", "demo", str(page), str(kept))
    assert (tmp_path / "kept.md").read_text() == "| kept |\n" and "| kept |" in page.read_text()
