"""Exact (compiled) against limited-memory Hessian on the paper's four cases, and the warm
re-solve of a built planner against one 1 kHz verification.

Run: ``python benchmarks/bench_hessian.py [--runs 3]``; writes the "hessian" and "warm"
sections of ``results/benchmarks.md``. In-process, IPOPT from the initial trajectory, no
fallback (each Hessian on its own), n = 8 and 20 control points; times are medians.
"""

from __future__ import annotations

import statistics
import time

from common import CASES, median_time, publish, runs_argument  # noqa: E402

from capaman_nlp import Planner, load_problem  # noqa: E402
from capaman_nlp.planning.verify import verify  # noqa: E402
from capaman_nlp.transcription.compiled.compiler import HESSIAN_CFLAGS  # noqa: E402

SIZES = (8, 20)


def hessian_table(runs: int) -> list[str]:
    rows = [
        "| case | model | n | L-BFGS: iterations | time [s] | f* | exact: iterations | time [s] | "
        "f* | exact / L-BFGS time |",
        "| :-- | :-- | --: | --: | --: | --: | --: | --: | --: | --: |",
    ]
    ratios = []
    for case, model in CASES:
        for n in SIZES:
            problem = load_problem(case).replace({"trajectory.control_points": n})
            cells, times = [], []
            for hessian in ("limited-memory", "exact"):
                pl = Planner(problem, model, hessian=hessian, fallback=False)
                t, sol = median_time(pl.solve, runs)
                assert sol.solver.compiled, "run `python -m capaman_nlp compile` first"
                cells += [
                    f"{sol.solver.iterations}",
                    f"{t:.3f}",
                    f"{sol.optimal.f:.5f}" + ("" if sol.ok else " (failed)"),
                ]
                times.append(t)
            ratios.append(times[1] / times[0])
            rows.append(
                f"| {case} | {model} | {n} | {' | '.join(cells)} | {times[1] / times[0]:.2f} |"
            )
    wins = sum(r < 1 for r in ratios)
    rows.append(
        f"\nMedian exact / L-BFGS time ratio over the {len(ratios)} rows: "
        f"{_median(ratios):.2f} (Hessian unit compiled at {' '.join(HESSIAN_CFLAGS)}); "
        f"the exact Hessian is faster in {wins} of {len(ratios)}, so the default "
        "(planning/options.py) "
        f"{'should be exact' if wins > len(ratios) // 2 else 'stays limited-memory'}."
    )
    return rows


def _median(values: list[float]) -> float:
    return float(statistics.median(values))


def warm_table(runs: int) -> list[str]:
    rows = [
        "| prototype, model | verify at 1 kHz [ms] | cold re-solve [ms] | warm re-solve [ms] "
        "(iterations) | warm / verify | step of the weights |",
        "| :-- | --: | --: | --: | --: | :-- |",
    ]
    base = load_problem("capaman_prototype")
    for model in ("simplified", "complete"):
        pl = Planner(base, model)
        first = pl.solve(base)
        t_ver = []
        for _ in range(5 * runs):
            t = time.perf_counter()
            verify(
                base,
                model,
                first.control_points,
                first.travel_time,
                first.verification.energy_quadrature_J,
            )
            t_ver.append(time.perf_counter() - t)
        for step in (0.02, 0.1):
            K = list(base.objective.weights)
            new = base.replace({"objective.weights": [K[0] + step, K[1] - step, K[2]]})
            cold, warm, it = [], [], 0
            for _ in range(max(runs, 3)):
                t = time.perf_counter()
                pl.solve(new)
                cold.append(time.perf_counter() - t)
                old = pl.solve(base)  # the planner's last solution: the old optimum
                t = time.perf_counter()
                sol = pl.solve(new, guess=(old.control_points, old.travel_time))
                warm.append(time.perf_counter() - t)
                it = sol.solver.iterations
            tv, tw = _median(t_ver), _median(warm)
            rows.append(
                f"| {model} | {1e3 * tv:.1f} | {1e3 * _median(cold):.0f} | {1e3 * tw:.0f} ({it}) | "
                f"{tw / tv:.1f}x | K1 +{step}, K2 -{step} |"
            )
    return rows


def main() -> None:
    runs = runs_argument(__doc__)
    head = f"Produced by `python benchmarks/bench_hessian.py --runs {runs}` (2 cores, in-process)."
    hess = "\n".join(
        [
            "## Exact (compiled) against limited-memory Hessian",
            "",
            head + " IPOPT from the initial "
            "trajectory, no fallback, both with compiled per-node derivatives:",
            "",
            *hessian_table(runs),
        ]
    )
    publish("hessian", hess)
    warm = "\n".join(
        [
            "## Warm re-solve",
            "",
            head + " A built planner re-solves the prototype for new weights: "
            "cold (from the initial trajectory) and warm (from its previous optimum, with its "
            "multipliers), against one verification of a plan on the 1 kHz grid:",
            "",
            *warm_table(runs),
        ]
    )
    publish("warm", warm)


if __name__ == "__main__":
    main()
