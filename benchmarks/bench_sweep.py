"""Sweep benchmark (issue: studies). Run: ``python benchmarks/bench_sweep.py [--runs 3]``.

The 66-point weight sweep of ``problems/studies/weights_simplex.yaml`` (step 0.1 on the
simplex, prototype, simplified model) with 1 and 2 local worker processes, from a clean
output folder each time: median wall time and points per second, and the ratio of the
two.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from common import CASES, ROOT, timed_process  # noqa: E402,F401

from capaman_nlp.studies import load_study, sweep  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    study = load_study(ROOT / "problems" / "studies" / "weights_simplex.yaml")
    n = len(study["points"])
    walls: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.runs):
            for w in (1, 2):
                out = Path(tmp) / f"w{w}"
                shutil.rmtree(out, ignore_errors=True)
                t = time.perf_counter()
                rows = sweep(study, workers=w, out=out)
                walls[w].append(time.perf_counter() - t)
                assert len(rows) == n
    print(f"{n}-point weight sweep, prototype, simplified model, {args.runs} runs\n")
    print("| workers | median wall [s] | points/s | ratio to 1 worker |")
    print("| --: | --: | --: | --: |")
    base = statistics.median(walls[1])
    for w in (1, 2):
        m = statistics.median(walls[w])
        print(f"| {w} | {m:.1f} | {n / m:.2f} | {m / base:.2f} |")


if __name__ == "__main__":
    main()
