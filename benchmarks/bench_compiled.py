"""Compiled per-node derivatives against the interpreted graph: scaling with n, cold cache,
whole process against SciPy SLSQP.

Run: ``python benchmarks/bench_compiled.py [--runs 3]`` (SLSQP part: ``pip install -e '.[bench]'``);
writes the "Compiled derivatives" section of ``results/benchmarks.md``.
Prototype problem, GA-free (IPOPT from the initial trajectory, limited-memory Hessian).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, median_time, publish, runs_argument, timed_process  # noqa: E402

from capaman_nlp import Planner, load_problem  # noqa: E402
from capaman_nlp.transcription import build_nlp  # noqa: E402

SIZES = (7, 8, 12, 16, 20, 30)  # 7: the fewest with smooth ends (3 fixed each end)


def solve_times(problem, model: str, compiled: bool, runs: int) -> tuple[float, float, int, float]:
    """(build [s], median solve [s], iterations, f*) of one problem."""
    t = time.perf_counter()
    pl = Planner(problem, model, fallback=False)
    if not compiled:
        pl.nlp = build_nlp(
            problem, model, hessian="limited-memory", compiled=False
        )  # solve() makes its IPOPT
    build = time.perf_counter() - t
    t_med, sol = median_time(pl.solve, runs)
    return build, t_med, sol.solver.iterations, sol.optimal.f


def scaling(runs: int) -> list[str]:
    base = load_problem("capaman_prototype")
    rows = [
        "| model | n | interpreted solve [s] | compiled solve [s] | ratio | iterations | ms per "
        "iteration (compiled) | f* |",
        "| :-- | --: | --: | --: | --: | --: | --: | --: |",
    ]
    ref = {}
    for model in ("simplified", "complete"):
        for n in SIZES:
            p = base.replace({"trajectory.control_points": n})
            _, ti, it, f = solve_times(p, model, False, runs)
            _, tc, itc, fc = solve_times(p, model, True, runs)
            ref[(model, n)] = tc
            rows.append(
                f"| {model} | {n} | {ti:.3f} | {tc:.3f} | {ti / tc:.1f}x | {itc} | "
                f"{1e3 * tc / max(itc, 1):.2f} | {fc:.5f} |"
            )
    for model in ("simplified", "complete"):
        rows.append(
            f"\nt(n = 20) / t(n = 8), {model}, compiled: {ref[(model, 20)] / ref[(model, 8)]:.2f} "
            "(the node count grows 3.4x)"
        )
    return rows


def cold_cache() -> list[str]:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, CAPAMAN_NLP_CACHE=tmp)
        out = []
        for label in (
            "cold cache (runs interpreted, builds the library in the background)",
            "warm cache (compiled)",
        ):
            wall, _ = timed_process(
                [
                    sys.executable,
                    "-m",
                    "capaman_nlp",
                    "solve",
                    "--start",
                    "initial",
                    "--no-plots",
                    "--quiet",
                    "--out",
                    f"{tmp}/run",
                ],
                ok_codes=(0,),
                env=env,
            )
            out.append(f"| {label} | {wall:.2f} |")
            # let the background build finish (both libraries: its marker goes) before the next
            # run; it went on compiling the Hessian library beside the SLSQP runs, which took 1.7 s
            # for 0.9 s
            deadline = time.time() + 120
            while time.time() < deadline and (
                list(Path(tmp).glob(".*.building")) or not list(Path(tmp).glob("*.so"))
            ):
                time.sleep(0.2)
    return ["| solve --start initial --no-plots, whole process | wall [s] |", "| :-- | --: |", *out]


def against_slsqp(runs: int) -> list[str]:
    problem = str(ROOT / "problems" / "capaman_prototype.yaml")
    rows = [
        "| whole process, prototype / complete | median wall [s] | ratio to SLSQP |",
        "| :-- | --: | --: |",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        theirs = [
            timed_process(
                [sys.executable, str(ROOT / "benchmarks" / "slsqp_cli.py"), problem, "complete"]
            )[0]
            for _ in range(runs)
        ]
        for label, extra in (
            ("solve --start initial --no-plots", ["--no-plots"]),
            ("solve --start initial (with figures)", []),
        ):
            ours = [
                timed_process(
                    [
                        sys.executable,
                        "-m",
                        "capaman_nlp",
                        "solve",
                        "--start",
                        "initial",
                        "--quiet",
                        "--out",
                        f"{tmp}/run",
                        *extra,
                    ]
                )[0]
                for _ in range(runs)
            ]
            rows.append(
                f"| {label} | {statistics.median(ours):.2f} | "
                f"{statistics.median(ours) / statistics.median(theirs):.2f} |"
            )
    rows.append(
        f"| SciPy SLSQP, FD gradients (slsqp_cli.py) | {statistics.median(theirs):.2f} | 1.00 |"
    )
    # the peer as the issue timed it (1.92 s then): its objective interpreted, not our compiled one
    env = dict(os.environ, CAPAMAN_NLP_COMPILE="0")
    slow = [
        timed_process(
            [sys.executable, str(ROOT / "benchmarks" / "slsqp_cli.py"), problem, "complete"],
            ok_codes=(0,),
            env=env,
        )[0]
        for _ in range(runs)
    ]
    rows.append(
        f"| SciPy SLSQP, FD gradients, interpreted objective (CAPAMAN_NLP_COMPILE=0) | "
        f"{statistics.median(slow):.2f} | "
        f"{statistics.median(slow) / statistics.median(theirs):.2f} |"
    )
    return rows


def main() -> None:
    runs = runs_argument(__doc__)
    text = "\n".join(
        [
            "## Compiled derivatives",
            "",
            f"Produced by `python benchmarks/bench_compiled.py --runs {runs}` (2 cores). "
            "In-process IPOPT solves from the initial trajectory (limited-memory Hessian), "
            "prototype problem:",
            "",
            *scaling(runs),
            "",
            *cold_cache(),
            "",
            *against_slsqp(runs),
            "",
        ]
    )
    publish("compiled", text)


if __name__ == "__main__":
    main()
