"""Every Warp kernel lists its parameters in groups, in one order: `# Model:` (static arrays and
options), `# State in:` (what changes during a pack, and this step's scratch), `# Out:` (what it
writes), as MuJoCo Warp's kernel analyzer enforces. Before the first group only a split launch's
`offset` may stand (solver.kernels.launch)."""

import ast
import re
from pathlib import Path

import pytest

SOLVER = Path(__file__).resolve().parents[2] / "solver"
GROUPS = ("Model", "State in", "Out")
GROUP_COMMENT = re.compile(r"#\s*(Model|State in|Out)\s*:")


def is_kernel(node: ast.FunctionDef) -> bool:
    return any(ast.unparse(d).split("(")[0] == "wp.kernel" for d in node.decorator_list)


def signature_problems(source: str) -> list[str]:
    """What is out of order in each kernel of `source`: a parameter outside every group, a group
    after a later one, a group given twice, a kernel that writes nothing."""
    lines = source.splitlines()
    problems = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.FunctionDef) or not is_kernel(node):
            continue
        group_at = {}  # line number -> group named by a comment on that line
        for number in range(node.lineno, node.args.args[-1].end_lineno + 1 if node.args.args else node.lineno):
            match = GROUP_COMMENT.search(lines[number - 1])
            if match and lines[number - 1].strip().startswith("#"):
                group_at[number] = match.group(1)
        seen, current = [], None
        for arg in node.args.args:
            starts = [n for n in group_at if n < arg.lineno]
            group = group_at[max(starts)] if starts else None
            if group is None:
                if arg.arg != "offset":
                    problems.append(f"{node.name}: {arg.arg} is in no group")
                continue
            if group != current:
                if group in seen:
                    problems.append(f"{node.name}: a second '{group}' group at {arg.arg}")
                elif seen and GROUPS.index(group) < GROUPS.index(seen[-1]):
                    problems.append(f"{node.name}: '{group}' after '{seen[-1]}' at {arg.arg}")
                seen.append(group)
                current = group
        if "Out" not in seen:
            problems.append(f"{node.name}: no 'Out' group")
    return problems


def kernel_files() -> list[Path]:
    return sorted(p for p in SOLVER.rglob("*.py") if "@wp.kernel" in p.read_text())


def test_the_solver_has_kernels_in_every_concept_that_launches_them():
    names = {p.relative_to(SOLVER).parts[0] for p in kernel_files()}
    assert {"kernels", "analysis", "run"} <= names


@pytest.mark.parametrize("path", kernel_files(), ids=lambda p: str(p.relative_to(SOLVER)))
def test_every_kernel_orders_model_then_state_then_out(path):
    assert signature_problems(path.read_text()) == []


GOOD = """
@wp.kernel
def good_kernel(
    offset: int,
    # Model:
    rest: wp.array(dtype=float),
    # State in:
    positions: wp.array(dtype=float),
    # Out:
    forces: wp.array(dtype=float),
):
    pass
"""


def test_a_kernel_in_the_right_order_passes():
    assert signature_problems(GOOD) == []


@pytest.mark.parametrize(
    "wrong, expected",
    [
        # State in before Model: the order most kernels had.
        (
            GOOD.replace("# Model:", "# tmp:").replace("# State in:", "# Model:").replace("# tmp:", "# State in:"),
            "'Model' after 'State in' at positions",
        ),
        # A parameter before every group that is not the launch offset.
        (GOOD.replace("    offset: int,\n", "    count: int,\n"), "count is in no group"),
        # Model given twice, around the State.
        (GOOD.replace("    # Out:\n", "    # Model:\n    k: float,\n    # Out:\n"), "a second 'Model' group at k"),
        # Nothing written.
        (GOOD.replace("    # Out:\n", ""), "no 'Out' group"),
    ],
)
def test_a_kernel_in_the_wrong_order_is_named(wrong, expected):
    problems = signature_problems(wrong)
    assert any(expected in p for p in problems), problems
