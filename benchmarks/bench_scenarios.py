"""Cost of robust planning: time per IPOPT iteration against the number of machines.

Run: ``python benchmarks/bench_scenarios.py [--runs 3]``; writes the "Robust planning"
section of ``results/benchmarks.md``.

The prototype (complete model, a single move, +-1 N m at every crank) planned for K
machines: the nominal one and K - 1 payloads evenly spread over 0..1 kg
(``scenarios`` as a list). Each scenario adds its torque rows (and, for ``worst``, its
power split and one epigraph row), so the NLP grows linearly in K; IPOPT's iterations
depend on the problem, so the cost is reported per iteration: the median over ``--runs``
solves of the IPOPT wall time over the iterations, with the ratio to K = 1 beside it.
"""

from __future__ import annotations

import numpy as np
from common import median_time, publish, runs_argument  # noqa: E402

from capaman_nlp import Planner, load_problem  # noqa: E402

MACHINES = (1, 2, 3, 5, 9)
MODES = ("nominal", "worst")


def robust_problem(k: int, mode: str):
    """The prototype with ``k`` machines (``k - 1`` payload scenarios over 0..1 kg)."""
    base = load_problem("capaman_prototype").replace({"limits.torque": [-1.0, 1.0]})
    if k == 1:
        return base
    payloads = np.linspace(0.0, 1.0, k - 1) if k > 2 else [1.0]
    scenarios = [{"name": f"payload-{m:g}kg", "masses.payload": float(m)} for m in payloads]
    return base.replace({"scenarios": scenarios, "objective.scenarios": mode})


def measure(k: int, mode: str, runs: int) -> dict[str, float]:
    """Rows of g, build time [s] and the median IPOPT time per iteration [ms] over ``runs``."""
    problem = robust_problem(k, mode)
    planner = Planner(problem, "complete")
    per_iteration = []

    def once() -> None:
        sol = planner.solve(problem)
        assert sol.status == "optimal", (k, mode, sol.status)
        per_iteration.append(
            planner.clock["ipopt"] / max(sol.solver.iterations, 1)  # type: ignore[attr-defined]
        )

    median_time(once, runs)
    return {
        "rows": float(planner.nlp.groups.size),
        "build": planner.build_time,
        "ms": 1e3 * float(np.median(per_iteration)),
        "iterations": float(planner.solve(problem).solver.iterations),
    }  # type: ignore[attr-defined]


def table(runs: int) -> str:
    lines = [
        "## Robust planning: cost per IPOPT iteration against the number of machines",
        "",
        f"`python benchmarks/bench_scenarios.py --runs {runs}`: the prototype, complete model, +-1 "
        "N m, K machines (the nominal and K - 1 payloads over 0..1 kg); median over the runs of "
        "the IPOPT time per iteration, and its ratio to K = 1.",
        "",
        "| objective.scenarios | K | rows of g | build [s] | iterations | ms / iteration | ratio "
        "to K = 1 |",
        "| :-- | --: | --: | --: | --: | --: | --: |",
    ]
    for mode in MODES:
        base = None
        for k in MACHINES:
            m = measure(k, mode, runs)
            base = base or m["ms"]
            lines.append(
                f"| {mode} | {k} | {m['rows']:.0f} | {m['build']:.2f} | {m['iterations']:.0f} | "
                f"{m['ms']:.2f} | {m['ms'] / base:.2f} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    publish("scenarios", table(runs_argument(__doc__)))
