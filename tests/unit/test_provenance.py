"""benchmarks.provenance.solver_digest: which solver code a benchmark figure was measured on."""

from benchmarks.provenance import solver_digest


def _tree(root, files: dict[str, str]) -> None:
    for relative, text in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_a_change_in_a_sub_package_changes_the_digest(tmp_path):
    _tree(tmp_path, {"__init__.py": "", "kernels/collision.py": "A = 1\n", "run/loop.py": "B = 2\n"})
    before = solver_digest(str(tmp_path))
    assert solver_digest(str(tmp_path)) == before  # the same files, the same digest
    (tmp_path / "kernels" / "collision.py").write_text("A = 3\n")
    assert solver_digest(str(tmp_path)) != before


def test_the_digest_follows_paths_and_skips_caches_and_other_files(tmp_path):
    _tree(tmp_path, {"kernels/a.py": "X = 1\n"})
    base = solver_digest(str(tmp_path))
    _tree(tmp_path, {"kernels/__pycache__/a.cpython-311.py": "junk", "kernels/notes.txt": "junk"})
    assert solver_digest(str(tmp_path)) == base
    (tmp_path / "kernels" / "a.py").rename(tmp_path / "kernels" / "b.py")  # same text, another module
    assert solver_digest(str(tmp_path)) != base


def test_a_row_names_the_full_commit_and_the_machine():
    from benchmarks.provenance import row_provenance

    row = row_provenance()
    assert set(row) == {"commit", "solver_modified", "machine"}
    assert len(row["commit"]) == 40 and int(row["commit"], 16) >= 0  # a full hash, not the short one
    assert row["machine"]["device"] == "cpu" and isinstance(row["solver_modified"], bool)
