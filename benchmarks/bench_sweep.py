"""Sweep benchmark (issue: studies). Run: ``python benchmarks/bench_sweep.py [--runs 3]``.

The 66-point weight sweep of ``problems/studies/weights_simplex.yaml`` (step 0.1 on the
simplex, prototype, simplified model) with 1 and 2 local worker processes, from a clean
output folder each time: median wall time and points per second, and the ratio of the
two; then where one in-process sweep's time goes (point solves: IPOPT, verification;
the table and figures). Writes the "sweep" section of ``results/benchmarks.md``.

With ``--baseline DIR`` (a checkout of the commit that measured the issue's 18.7 s / 11.1 s,
before the compiled derivatives: ``git worktree add DIR b4c03de``), the same sweep of that
checkout and of this one, each in a fresh process that times its ``sweep()`` call alone,
alternating in the same rounds: the issue's "5x against a rerun of that commit beside it".
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import ROOT, publish  # noqa: E402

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


#: One timed sweep in a fresh process of a checkout: its sweep() call alone, in seconds.
TIMED_SWEEP = """
import shutil, sys, tempfile, time
from pathlib import Path
from capaman_nlp.studies import load_study, sweep
study = load_study(Path("problems/studies/weights_simplex.yaml"))
with tempfile.TemporaryDirectory() as tmp:
    t = time.perf_counter()
    rows = sweep(study, workers=int(sys.argv[1]), out=Path(tmp) / "out")
    wall = time.perf_counter() - t
assert len(rows) == len(study["points"])
print(wall)
"""


def timed_sweep(tree: Path, workers: int) -> float:
    """The sweep() time [s] of the checkout ``tree`` with ``workers``, in a fresh process."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(tree)
    out = subprocess.run(
        [sys.executable, "-c", TIMED_SWEEP, str(workers)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def beside(baseline: Path, runs: int) -> list[str]:
    """The sweep of ``baseline`` and of this checkout in the same rounds, fresh processes."""
    walls: dict[tuple[str, int], list[float]] = {}
    for _ in range(runs):
        for w in (1, 2):
            for name, tree in (("baseline", baseline), ("this", ROOT)):
                walls.setdefault((name, w), []).append(timed_sweep(tree, w))
    head = subprocess.run(
        ["git", "-C", str(baseline), "log", "-1", "--format=%h"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    rows = [
        f"Beside a rerun of the issue's commit ({head or baseline.name}), in the same rounds, "
        f"each sweep() timed in a fresh process, median of {runs}:",
        "",
        "| workers | the issue's commit [s] | this checkout [s] | speed-up | 5x met |",
        "| --: | --: | --: | --: | :-- |",
    ]
    for w in (1, 2):
        b, t = (statistics.median(walls[(k, w)]) for k in ("baseline", "this"))
        rows.append(
            f"| {w} | {b:.1f} | {t:.1f} | {b / t:.1f}x | {'yes' if b / t >= 5 else '**no**'} |"
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs, median reported (default: 3)")
    ap.add_argument(
        "--baseline",
        type=Path,
        default=None,
        help="a checkout of the issue's commit, timed beside this one",
    )
    args = ap.parse_args()
    runs = args.runs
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
        f"Produced by `python benchmarks/bench_sweep.py --runs {runs}"
        f"{' --baseline DIR' if args.baseline else ''}` (2 cores). "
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
    extra = ["", *beside(args.baseline.resolve(), runs)] if args.baseline else []
    text = "\n".join([*lines, *extra, "", *parts])
    publish("sweep", text)


if __name__ == "__main__":
    main()
