"""The planning strategies behind ``solve``: IPOPT from the initial trajectory, from the
GA's best individual, from several GA individuals (multistart), or the GA alone.

Each strategy is a composition of the same parts: one :class:`~capaman_nlp.solver.Planner`
(one built NLP, one IPOPT instance) and :func:`~capaman_nlp.seeding.run_ga`. The stages
are recorded in ``Solution.stages`` (f, E, Tt, J and wall time of each), so GA alone and
GA + IPOPT can be read side by side.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .exceptions import ProblemError
from .ga import GASettings
from .seeding import distinct_starts, run_ga
from .solver import Planner, Solution

if TYPE_CHECKING:
    from .problem import Problem

STARTS = ("initial", "ga", "multistart")
SOLVERS = ("ipopt", "ga")


def solve(problem: "Problem", model: str = "complete", *, start: str = "ga", solver: str = "ipopt",
          starts: int = 4, ga: GASettings | None = None, rng_seed: int = 0,
          progress: Callable[[int, float, float, float], None] | None = None,
          guess: tuple[np.ndarray, float] | None = None, hessian: str = "limited-memory",
          nodes_per_span: int | None = None, ipopt: dict[str, Any] | None = None,
          refine: int = 3) -> Solution:
    """Plan the optimal trajectory of ``problem`` (eq. 15).

    Args:
        model: ``"simplified"`` or ``"complete"``.
        start: IPOPT's initial guess: ``"initial"`` (the problem's initial trajectory),
            ``"ga"`` (the GA's best individual) or ``"multistart"`` (IPOPT from the
            ``starts`` best distinct GA individuals, best result kept). Ignored when
            ``guess`` = (control points (3, n) [rad], Tt [s]) is given.
        solver: ``"ipopt"``, or ``"ga"`` for the GA alone (the paper's method).
        ga: GA settings (GAOT's defaults); rng_seed: seed of the GA (bit-for-bit repeatable).
        progress: per-generation callback of the GA, e.g.
            :func:`capaman_nlp.seeding.terminal_progress`.
        hessian, nodes_per_span, ipopt, refine: as :class:`~capaman_nlp.solver.Planner`.

    Returns:
        :class:`~capaman_nlp.solver.Solution`; check ``.ok`` and ``.status``.
    """
    return solve_with_planner(problem, model, start=start, solver=solver, starts=starts, ga=ga,
                              rng_seed=rng_seed, progress=progress, guess=guess, hessian=hessian,
                              nodes_per_span=nodes_per_span, ipopt=ipopt, refine=refine)[1]


def solve_with_planner(problem: "Problem", model: str = "complete", *, start: str = "ga",
                       solver: str = "ipopt", starts: int = 4, ga: GASettings | None = None,
                       rng_seed: int = 0, progress: Callable[[int, float, float, float], None] | None = None,
                       guess: tuple[np.ndarray, float] | None = None, hessian: str = "limited-memory",
                       nodes_per_span: int | None = None, ipopt: dict[str, Any] | None = None,
                       refine: int = 3) -> tuple[Planner, Solution]:
    """:func:`solve`, also returning the :class:`~capaman_nlp.solver.Planner` it built
    (to re-solve or to take sensitivities without building again)."""
    if start not in STARTS:
        raise ProblemError("start", start, f"must be one of {STARTS}")
    if solver not in SOLVERS:
        raise ProblemError("solver", solver, f"must be one of {SOLVERS}")
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise ProblemError("starts", starts, "must be an integer >= 1")
    planner = Planner(problem, model, hessian=hessian, nodes_per_span=nodes_per_span, ipopt=ipopt)
    problem = planner.problem
    if guess is not None or (solver == "ipopt" and start == "initial"):
        sol = planner.solve(guess=guess, refine=refine)
        sol.stages.append(sol.stage("ipopt", planner.build_time + sol.solver["solve_time_s"],
                                    start="guess" if guess is not None else "initial"))
        return planner, sol

    t0 = time.perf_counter()
    adapter, res = run_ga(planner.nlp, problem, ga, rng_seed, progress)
    settings = ga or GASettings()
    ga_info = {"name": "ga", "return_status": "feasible" if res.feasible else "no_feasible_individual",
               "settings": dict(vars(settings)), "rng_seed": rng_seed, "generations": settings.generations,
               "evaluations": res.evaluations, "best_violation": res.violation,
               "build_time_s": planner.build_time, "solve_time_s": res.time_s, "eval_time_s": res.eval_time_s}
    ga_sol = _verified_ga_plan(planner, problem, adapter, res, ga_info)
    ga_time = planner.build_time + (time.perf_counter() - t0)
    ga_stage = ga_sol.stage("ga", ga_time, evaluations=res.evaluations, feasible=res.feasible)
    ga_extra = {"history": res.history, "settings": ga_info["settings"], "rng_seed": rng_seed,
                "evaluations": res.evaluations, "time_s": res.time_s, "eval_time_s": res.eval_time_s,
                "feasible": res.feasible, "f": res.f}
    if solver == "ga":
        ga_sol.stages.append(ga_stage)
        ga_sol.extra["ga"] = ga_extra
        return planner, ga_sol

    zs = ([res.best] if start == "ga" else distinct_starts(adapter, res, starts)) or [res.best]
    runs: list[Solution] = []
    records = []
    for k, z in enumerate(zs):
        t = time.perf_counter()
        s = planner.solve(guess=adapter.to_guess(z), refine=refine)
        runs.append(s)
        records.append({"start": k, "ga_f": float(adapter.evaluate(z[None, :])[0][0]),
                        "status": s.status, "f": s.optimal.f, "iterations": s.solver["iterations"],
                        "time_s": time.perf_counter() - t})
    ok = [s for s in runs if s.ok]
    best = min(ok or runs, key=lambda s: s.optimal.f)
    ipopt_time = sum(r["time_s"] for r in records)
    # GA + IPOPT is never reported worse than the GA alone: keep the GA's plan if IPOPT
    # failed, or ended higher, from its start (IPOPT is not monotone in f).
    kept = best
    if ga_sol.ok and (not best.ok or best.optimal.f > ga_sol.optimal.f):
        kept = ga_sol
    kept.stages.extend([ga_stage, best.stage("ipopt", ipopt_time, start=start, starts=len(zs))])
    kept.extra["ga"] = ga_extra
    kept.extra["kept"] = "ga" if kept is ga_sol else "ipopt"
    if start == "multistart":
        kept.extra["multistart"] = records
    return planner, kept


GA_VERIFY_CANDIDATES = 20


def _verified_ga_plan(planner: Planner, problem: "Problem", adapter: Any, res: Any,
                      info: dict[str, Any]) -> Solution:
    """The GA's plan: its best individual, or, when that one leaves a torque or stroke
    limit between the constraint points (the GA sees the limits only there), the best of
    the next feasible individuals that passes the fine-grid verification."""
    status = "feasible" if res.feasible else "infeasible"
    best = planner.solution(problem, *adapter.to_guess(res.best), status=status, solver_info=info)
    if best.ok or not res.feasible:
        return best
    for k, (z, v) in enumerate(zip(res.population[:GA_VERIFY_CANDIDATES], res.pop_violation)):
        if v > 0:
            break
        cand = planner.solution(problem, *adapter.to_guess(z), status=status, solver_info=info)
        if cand.ok:
            cand.solver = {**info, "picked_rank": k, "note": "the best individual left a limit between "
                           "constraint points; this is the best one that passes the fine-grid check"}
            return cand
    return best
