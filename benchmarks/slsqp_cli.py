"""Whole-process SLSQP baseline: ``python benchmarks/slsqp_cli.py PROBLEM MODEL``.

Imports, builds the same objective and constraints, runs SciPy SLSQP with
finite-difference gradients and prints one JSON line. Used by ``bench_solve.py`` to
time a process against ``python -m capaman_nlp solve`` side by side.
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from baselines import slsqp  # noqa: E402

from capaman_nlp import load_problem  # noqa: E402

if __name__ == "__main__":
    r = slsqp(load_problem(sys.argv[1]), sys.argv[2])
    print(json.dumps({k: v for k, v in r.items() if k != "message"}))
