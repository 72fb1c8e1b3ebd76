"""GA benchmark (issue: GA seed). Run: ``python benchmarks/bench_ga.py [--runs 3]``.

GAOT's default settings (population 80, 100 generations) on the paper's four cases:
whole GA wall time, time per generation and the share spent in the batched CasADi
evaluation (medians of --runs runs with seeds 0, 1, ...), the GA's f and the f that
IPOPT reaches from its best individual.
"""

from __future__ import annotations

import statistics

from common import CASES, ROOT, runs_argument, timed_process  # noqa: E402,F401

from capaman_nlp import GASettings, load_problem  # noqa: E402
from capaman_nlp.planning import Planner  # noqa: E402
from capaman_nlp.planning.seeding import run_ga  # noqa: E402


def main() -> None:
    runs = runs_argument(__doc__)
    s = GASettings()
    med = statistics.median
    print(f"GA: population {s.population}, {s.generations} generations (GAOT defaults)\n")
    print(
        "| case | GA wall [s] | per generation [ms] | evaluating [%] | evaluations | GA f | GA + "
        "IPOPT f |"
    )
    print("| :-- | --: | --: | --: | --: | --: | --: |")
    for name, model in CASES:
        pr = load_problem(ROOT / "problems" / f"{name}.yaml")
        planner = Planner(pr, model)
        walls, shares, fs, fi = [], [], [], []
        for seed in range(runs):
            adapter, res = run_ga(planner.nlp, pr, s, seed)
            walls.append(res.time_s)
            shares.append(100 * res.eval_time_s / res.time_s)
            fs.append(res.f)
            fi.append(planner.solve(guess=adapter.to_guess(res.best)).optimal.f)
        print(
            f"| {name} / {model} | {med(walls):.2f} | {1e3 * med(walls) / s.generations:.1f} | "
            f"{med(shares):.0f} | {res.evaluations} | {med(fs):.4f} | {med(fi):.4f} |"
        )


if __name__ == "__main__":
    main()
