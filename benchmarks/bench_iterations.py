"""Are IPOPT's iteration counts predictable? The issue's targets, measured.

Run: ``python benchmarks/bench_iterations.py [--runs 3] [--variants]``; writes the
"Iterations against the number of control points" section of ``results/benchmarks.md``
(``--variants``: also the same problems under the other solver settings of
:data:`VARIANTS`, about 10 minutes more).

For each problem (the paper's four cases, and three of ours with longer moves) and each
number of control points n in :data:`SIZES`: ``solve(problem, model, start="initial")``,
IPOPT from the problem's initial trajectory, every pass of the fine-grid tightening
included. Per problem the table gives the iterations and the in-process solve time
(median of ``--runs``) at each n, the worst over the sizes against their median (target
at most 2x) and the time at 20 control points against the time at 8 (target at most 3.5).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
from common import publish  # noqa: E402

from capaman_nlp import load_problem, solve  # noqa: E402
from capaman_nlp.apps.paper import CASES  # noqa: E402
from capaman_nlp.transcription.nlp import NLP  # noqa: E402

SIZES = (8, 12, 20, 30)
#: Ours, with longer moves than the paper's: the prototype's leg 2 travelling 50 deg, the
#: same on the complete model, and the minimum-time problem over that move.
LONG = {
    "capaman_prototype": {
        "trajectory.end_deg": [88.0, 110.0, 98.0],
        "limits.time": [0.1, 1.0],
        "trajectory.initial_time": 0.6,
    }
}
OURS = (
    ("capaman_prototype", "simplified", LONG["capaman_prototype"], "prototype, leg 2 50 deg"),
    ("capaman_prototype", "complete", LONG["capaman_prototype"], "prototype, leg 2 50 deg"),
    (
        "min_time",
        "complete",
        {
            "trajectory.end_deg": [88.0, 110.0, 98.0],
            "limits.torque": None,
            "limits.time": [0.05, 2.0],
            "trajectory.initial_time": 0.8,
        },
        "min_time, leg 2 50 deg",
    ),
)


#: Other solver settings tried against the targets (``--variants``), from the initial
#: trajectory: the limited-memory update over all of x (``"update": "all"``, not a solve()
#: option: :func:`measure` applies it), the exact (compiled) Hessian, and limited-memory
#: IPOPT with one option changed each, the changes that moved the iteration counts most in
#: a search over IPOPT's limited-memory and barrier options (docs/performance.md).
VARIANTS: dict[str, dict[str, Any]] = {
    "L-BFGS over all of x (before 742593f)": {"update": "all"},
    "exact Hessian": {"hessian": "exact"},
    "alpha_for_y = full": {"ipopt": {"alpha_for_y": "full"}},
    "limited_memory_max_history = 20": {"ipopt": {"limited_memory_max_history": 20}},
    "mu_strategy = monotone, mu_init = 1e-2": {
        "ipopt": {"mu_strategy": "monotone", "mu_init": 1e-2}
    },
}


@contextlib.contextmanager
def _update_over_all_of_x() -> Iterator[None]:
    """IPOPT's limited-memory update over every variable, as before 742593f built it in the
    spline's (``NLP.quasi_newton_variables`` all true: IPOPT's default, every variable
    nonlinear).
    """
    prop = NLP.quasi_newton_variables
    NLP.quasi_newton_variables = property(lambda self: np.ones(self.blocks.size, dtype=bool))
    try:
        yield
    finally:
        NLP.quasi_newton_variables = prop


def measure(problem, model: str, runs: int, start: str, **options: Any) -> tuple[int, float, str]:
    """(IPOPT iterations of the last solve, or the LPs of a minimum-time move planned by linear
    programs, median solve time [s], status) from ``start``, with the :class:`SolveOptions`
    ``options`` (and ``update="all"``: the update over all of x, :func:`_update_over_all_of_x`).
    """
    times, sol = [], None
    options = dict(options)
    update = options.pop("update", None)
    with _update_over_all_of_x() if update == "all" else contextlib.nullcontext():
        for _ in range(runs):
            t = time.perf_counter()
            sol = solve(problem, model, start=start, **options)
            times.append(time.perf_counter() - t)
    assert sol is not None
    count = getattr(sol.solver, "iterations", getattr(sol.solver, "lps", 0))
    return int(count), statistics.median(times), sol.status.value


def row(
    label: str, base, model: str, runs: int, start: str, **options: Any
) -> tuple[str, bool, bool]:
    """One problem's table row, whether both targets are met, and whether the iterations'."""
    cells, iters, secs = [], {}, {}
    for n in SIZES:
        p = base.replace({"trajectory.control_points": n})
        it, t, status = measure(p, model, runs, start, **options)
        iters[n], secs[n] = it, t
        lps = " LPs" if label.startswith("min_time") else ""
        cells.append(f"{it}{lps} / {t:.2f}" + ("" if status == "optimal" else f" ({status})"))
    med = statistics.median(iters.values())
    worst = max(iters.values()) / med
    growth = secs[20] / secs[8]
    ok = worst <= 2.0 and growth <= 3.5
    return (
        (
            f"| {label} / {model} | " + " | ".join(cells) + f" | {worst:.2f} | {growth:.2f} | "
            f"{'yes' if ok else '**no**'} |"
        ),
        ok,
        worst <= 2.0,
    )


def table(runs: int, start: str) -> str:
    words = {
        "initial": "IPOPT from the initial trajectory",
        "coarse": "the move solved first with 8 control points, refitted to n (least squares, "
        "exact where the knots nest), IPOPT from there; the iterations are the fine solve's, the "
        "time the whole call's",
    }
    head = [
        f"### start = {start}",
        "",
        f"`solve(problem, model, start='{start}')` at each n ({words[start]}; tightening passes "
        "included); each cell is IPOPT's iterations / the median solve time [s]; the "
        "minimum-time move is planned by linear programs (docs/time_optimal.md), its cells count "
        "its LPs.",
        "",
        "| problem / model | "
        + " | ".join(f"n = {n}" for n in SIZES)
        + " | worst / median iterations | "
        "t(20) / t(8) | both met |",
        "| :-- | " + " | ".join("--:" for _ in SIZES) + " | --: | --: | :-- |",
    ]
    rows, met = [], 0
    for name, model in CASES:
        r, ok, _ = row(name, load_problem(name), model, runs, start)
        rows.append(r)
        met += ok
    for name, model, changes, label in OURS:
        r, ok, _ = row(label, load_problem(name).replace(changes), model, runs, start)
        rows.append(r)
        met += ok
    return "\n".join(
        head + rows + ["", f"Both targets met on {met} of {len(CASES) + len(OURS)} problems."]
    )


def variants_table(runs: int) -> str:
    """The IPOPT problems of :func:`table` under each of :data:`VARIANTS`, from the initial
    trajectory (the minimum-time move is planned by linear programs: no IPOPT option applies).
    """
    head = [
        "### Other solver settings (start = initial)",
        "",
        "The same IPOPT problems and sizes under other settings, each cell IPOPT's iterations / "
        "the median solve time [s] (an iteration count with * includes the exact-Hessian "
        "retry after 150 limited-memory iterations).",
        "",
        "| setting | problem / model | "
        + " | ".join(f"n = {n}" for n in SIZES)
        + " | worst / median iterations | t(20) / t(8) | both met |",
        "| :-- | :-- | " + " | ".join("--:" for _ in SIZES) + " | --: | --: | :-- |",
    ]
    problems = [(name, load_problem(name), model) for name, model in CASES] + [
        (label, load_problem(name).replace(changes), model)
        for name, model, changes, label in OURS
        if not label.startswith("min_time")
    ]
    rows, summary = [], []
    for setting, options in VARIANTS.items():
        met = steady = 0
        for label, base, model in problems:
            r, ok, iterations_ok = row(label, base, model, runs, "initial", **options)
            rows.append(f"| {setting} {r}")
            met, steady = met + ok, steady + iterations_ok
        summary.append(
            f"{setting}: both met on {met} of {len(problems)}, the iterations' target on {steady}"
        )
    return "\n".join(head + rows + ["", "; ".join(summary) + "."])


def report(runs: int, variants: bool) -> str:
    intro = [
        "## Iterations against the number of control points",
        "",
        f"`python benchmarks/bench_iterations.py --runs {runs}"
        f"{' --variants' if variants else ''}`, in-process, the limited-memory "
        "Hessian (the default). Targets of the issue: the worst iteration count at most 2x the "
        "median over the sizes, and t(20) / t(8) at most 3.5.",
        "",
    ]
    tables = [table(runs, "initial"), table(runs, "coarse")]
    if variants:
        tables.append(variants_table(runs))
    return "\n".join(intro) + "\n" + "\n\n".join(tables)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs per solve, median (default 3)")
    ap.add_argument("--variants", action="store_true", help="also the settings of VARIANTS (slow)")
    args = ap.parse_args()
    publish("iterations", report(args.runs, args.variants))


if __name__ == "__main__":
    main()
