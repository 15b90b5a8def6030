"""Runs many `apak` command lines in one interpreter, for tests/e2e/test_bad_inputs.py.

Each case gets what a process of its own would give a user: the exit status `apak.cli.main`
returns (or its SystemExit), everything written to file descriptors 1 and 2 while it ran (Python's
and C++'s alike: USD's and Warp's messages bypass sys.stderr), and a traceback on stderr with
status 1 if an exception escapes, as the interpreter would print. One interpreter for all of them
saves the start-up (Python, NumPy, USD: about half a second a command line), which is most of what
a refused input costs.

    python tests/e2e/cli_batch.py < cases.json > results.json

cases.json: [{"argv": [...], "cwd": "..."}, ...]; results.json: [{"returncode", "stdout", "stderr", "seconds"}, ...].
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
import traceback


def run_one(argv: list[str], cwd: str) -> dict:
    from apak.cli import main

    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        here = os.getcwd()
        start = time.perf_counter()
        try:
            os.chdir(cwd)
            try:
                code = main(list(argv))
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except BaseException:
                traceback.print_exc()
                code = 1
        finally:
            seconds = time.perf_counter() - start
            os.chdir(here)
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        out.seek(0)
        err.seek(0)
        return {
            "returncode": int(code or 0),
            "stdout": out.read().decode("utf-8", "replace"),
            "stderr": err.read().decode("utf-8", "replace"),
            "seconds": seconds,
        }


def main() -> int:
    cases = json.load(sys.stdin)
    results = [run_one(case["argv"], case["cwd"]) for case in cases]
    sys.stdout.write(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
