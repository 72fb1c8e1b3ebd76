"""Sweep benchmark (issue: studies). Run: ``python benchmarks/bench_sweep.py [--runs 3]``.

The 66-point weight sweep of ``problems/studies/weights_simplex.yaml`` (step 0.1 on the
simplex, prototype, simplified model) with 1 and 2 local worker processes, from a clean
output folder each time: median wall time and points per second, and the ratio of the
two; then where one in-process sweep's time goes (point solves: IPOPT, verification;
the table and figures). Writes the "sweep" section of ``results/benchmarks.md``.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from common import ROOT, publish, runs_argument  # noqa: E402

import capaman_nlp.studies.runner as runner  # noqa: E402
from capaman_nlp.planning.planner import Planner  # noqa: E402
from capaman_nlp.records import IpoptInfo  # noqa: E402
from capaman_nlp.studies import load_study, sweep  # noqa: E402

BEFORE = {1: 18.7, 2: 11.1}  # s, the numbers (another run, not this one)


def breakdown(study: dict[str, Any], tmp: Path) -> list[str]:
    """Where one 1-worker sweep's time goes: solver clocks summed over the points, the
    write_study step (table, figures), and the rest.
    """
    clocks = {"ipopt": 0.0, "verification": 0.0, "write": 0.0, "iterations": 0.0}
    solve, write = Planner.solve, runner.write_study

    def timed_solve(self, *a, **k):  # type: ignore[no-untyped-def]
        sol = solve(self, *a, **k)
        clocks["ipopt"] += self.clock["ipopt"]
        clocks["verification"] += self.clock["verification"]
        clocks["iterations"] += sol.solver.iterations if isinstance(sol.solver, IpoptInfo) else 0
        return sol

    def timed_write(*a, **k):  # type: ignore[no-untyped-def]
        t = time.perf_counter()
        write(*a, **k)
        clocks["write"] += time.perf_counter() - t

    Planner.solve, runner.write_study = timed_solve, timed_write  # type: ignore[method-assign]
    try:
        t = time.perf_counter()
        rows = sweep(study, workers=1, out=tmp / "profile")
        wall = time.perf_counter() - t
    finally:
        Planner.solve, runner.write_study = solve, write  # type: ignore[method-assign]
    rest = wall - clocks["ipopt"] - clocks["verification"] - clocks["write"]
    n = len(rows)
    return [
        "| one 1-worker sweep | [s] | share |",
        "| :-- | --: | --: |",
        f"| IPOPT ({clocks['iterations']:.0f} iterations, {clocks['iterations'] / n:.0f} a point) "
        f"| {clocks['ipopt']:.2f} | {clocks['ipopt'] / wall:.0%} |",
        f"| verification (1 kHz grid) | {clocks['verification']:.2f} | "
        f"{clocks['verification'] / wall:.0%} |",
        f"| table and figures (write_study) | {clocks['write']:.2f} | "
        f"{clocks['write'] / wall:.0%} |",
        f"| the rest (build, journal, packing) | {rest:.2f} | {rest / wall:.0%} |",
        f"| total | {wall:.2f} | 100% |",
    ]


def main() -> None:
    runs = runs_argument(__doc__)
    study = load_study(ROOT / "problems" / "studies" / "weights_simplex.yaml")
    n = len(study["points"])
    walls: dict[int, list[float]] = {1: [], 2: []}
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(runs):
            for w in (1, 2):
                out = Path(tmp) / f"w{w}"
                shutil.rmtree(out, ignore_errors=True)
                t = time.perf_counter()
                rows = sweep(study, workers=w, out=out)
                walls[w].append(time.perf_counter() - t)
                assert len(rows) == n and all(r["ok"] for r in rows)
        parts = breakdown(study, Path(tmp))
    load1 = os.getloadavg()
    lines = [
        "## Weight sweep",
        "",
        f"Produced by `python benchmarks/bench_sweep.py --runs {runs}` (2 cores). "
        f"The {n}-point weight sweep, prototype, simplified model, median of {runs} runs. "
        "Machine load (os.getloadavg, 1/5/15 min) at the start: "
        f"{', '.join(f'{x:.2f}' for x in load0)}; at the end: "
        f"{', '.join(f'{x:.2f}' for x in load1)} (above ~2, other processes shared the 2 cores "
        "and every time is inflated):",
        "",
        "| workers | median wall [s] | points/s | ratio to 1 worker | the issue's number [s] | "
        "speed-up |",
        "| --: | --: | --: | --: | --: | --: |",
    ]
    base = statistics.median(walls[1])
    for w in (1, 2):
        m = statistics.median(walls[w])
        lines.append(
            f"| {w} | {m:.1f} | {n / m:.2f} | {m / base:.2f} | {BEFORE[w]} | {BEFORE[w] / m:.1f}x |"
        )
    text = "\n".join([*lines, "", *parts])
    publish("sweep", text)


if __name__ == "__main__":
    main()
