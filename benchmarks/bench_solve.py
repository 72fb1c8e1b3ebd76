"""Benchmark of the solve (issue: the NLP). Run: ``python benchmarks/bench_solve.py [--runs 5]``.

Reports, for the paper's four cases: build time, solve time and IPOPT iterations
(medians of --runs runs), the re-solve time of an already built NLP with new weights,
and, for the prototype / complete model, the whole-process wall time of
``python -m capaman_nlp solve --model complete --start initial`` beside a whole-process
SciPy SLSQP run with finite-difference gradients on the same objective and
constraints (``slsqp_cli.py``), with their ratio. Needs the ``bench`` extra (SciPy).
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from common import CASES, ROOT, runs_argument, timed_process  # noqa: E402,F401

from capaman_nlp import load_problem  # noqa: E402
from capaman_nlp.planning import Planner  # noqa: E402


def main() -> None:
    runs = runs_argument(__doc__, 5)
    med = statistics.median
    print(
        "| case | build [s] | solve [s] | iterations | f* | re-solve, new weights [s] | warm "
        "re-solve [s] |"
    )
    print("| :-- | --: | --: | --: | --: | --: | --: |")
    for name, model in CASES:
        pr = load_problem(ROOT / "problems" / f"{name}.yaml")
        builds, solves, iters, resolves, warm = [], [], [], [], []
        for _ in range(runs):
            pl = Planner(pr, model)
            s = pl.solve()
            builds.append(pl.build_time)
            solves.append(s.solver.solve_time_s)
            iters.append(s.solver.iterations)
            t = time.perf_counter()
            other = pl.solve(pr.replace({"objective.weights": [0.5, 0.2, 0.3]}))
            resolves.append(time.perf_counter() - t)
            t = time.perf_counter()  # a sweep's step: start from the neighbouring optimum
            pl.solve(
                pr.replace({"objective.weights": [0.45, 0.25, 0.3]}),
                guess=(other.control_points, other.travel_time),
            )
            warm.append(time.perf_counter() - t)
        print(
            f"| {name} / {model} | {med(builds):.3f} | {med(solves):.3f} | {med(iters):.0f} | "
            f"{s.optimal.f:.4f} | {med(resolves):.3f} | {med(warm):.3f} |"
        )
    problem = str(ROOT / "problems" / "capaman_prototype.yaml")
    ours, theirs, f_ours, f_slsqp = [], [], None, None
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(runs):
            t, _ = timed_process(
                [
                    sys.executable,
                    "-m",
                    "capaman_nlp",
                    "solve",
                    "--model",
                    "complete",
                    "--start",
                    "initial",
                    "--quiet",
                    "--out",
                    f"{tmp}/run",
                ]
            )
            ours.append(t)
            t, out = timed_process(
                [sys.executable, str(ROOT / "benchmarks" / "slsqp_cli.py"), problem, "complete"]
            )
            theirs.append(t)
            f_slsqp = json.loads(out)["f"]
        f_ours = json.loads(Path(f"{tmp}/run/solution.json").read_text())["optimal"]["f"]
    print()
    print("| whole process, prototype / complete | median wall [s] | f* | ratio to SLSQP |")
    print("| :-- | --: | --: | --: |")
    print(
        f"| python -m capaman_nlp solve (IPOPT, files and figures written) | {med(ours):.2f} | "
        f"{f_ours:.5f} | {med(ours) / med(theirs):.2f} |"
    )
    print(
        f"| SciPy SLSQP, FD gradients (slsqp_cli.py) | {med(theirs):.2f} | {f_slsqp:.5f} | 1.00 |"
    )


if __name__ == "__main__":
    main()
