"""A command imports what it uses (issue 24): ``--help``, ``inspect`` and a solve without
figures leave matplotlib, MuJoCo, Dask's distributed and tqdm alone, each run as a
process of its own that reports its ``sys.modules`` at exit; a solve with figures imports
matplotlib only in the figures' process.
"""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest
from helpers import ROOT

HEAVY = ("matplotlib", "mujoco", "distributed", "tqdm")
#: ``python -m capaman_nlp ARGS``, then print which of HEAVY this process imported.
PROBE = (
    "import atexit, runpy, sys\n"
    f"atexit.register(lambda: print('IMPORTED', [m for m in {HEAVY!r} if m in sys.modules]))\n"
    "sys.argv = ['capaman_nlp'] + sys.argv[1:]\n"
    "runpy.run_module('capaman_nlp', run_name='__main__', alter_sys=True)\n"
)


def imported(*args: str) -> list[str]:
    """Which of HEAVY ``python -m capaman_nlp ARGS`` imported (it must exit 0)."""
    r = subprocess.run(
        [sys.executable, "-c", PROBE, *args], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert r.returncode == 0, r.stderr[-2000:]
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("IMPORTED ")]
    assert len(line) == 1, r.stdout[-2000:]
    return ast.literal_eval(line[0][len("IMPORTED ") :])


@pytest.mark.parametrize("args", [("--help",), ("solve", "--help"), ("inspect",)], ids=" ".join)
def test_help_and_inspect_import_none_of_the_heavy_modules(args):
    assert imported(*args) == []


def test_a_solve_without_figures_imports_none_of_them(tmp_path):
    assert (
        imported(
            "solve", "--start", "initial", "--no-plots", "--quiet", "--out", str(tmp_path / "o")
        )
        == []
    )


@pytest.mark.slow
def test_a_solve_with_figures_leaves_matplotlib_to_the_figures_process(tmp_path):
    out = tmp_path / "o"
    assert imported("solve", "--start", "initial", "--quiet", "--out", str(out)) == []
    assert (out / "torques.png").is_file()
