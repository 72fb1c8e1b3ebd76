"""The planning strategies behind ``solve``: IPOPT from the initial trajectory, from the
GA's best individual, from several GA individuals (multistart), or the GA alone.

Each strategy is a composition of the same parts: one :class:`~.ipopt.Planner` (one
built NLP, one IPOPT instance) and :func:`~.seeding.run_ga`. The stages
are recorded in ``Solution.stages`` (f, E, Tt, J and wall time of each), so GA alone and
GA + IPOPT can be read side by side.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Any

from ..problem import Problem
from ..records import GAInfo, GARecord, IpoptInfo, Solution, SolverInfo, StartRecord, Status
from .ga import GAResult
from .guards import holding_violations
from .ipopt import Planner
from .options import SolveOptions
from .seeding import CapamanGA, distinct_starts, run_ga


def solve(problem: Problem, model: str = "complete", options: SolveOptions | None = None,
          **overrides: Any) -> Solution:
    """Plan the optimal trajectory of ``problem`` (eq. 15).

    Args:
        problem: a validated problem; model: ``"simplified"`` or ``"complete"``.
        options: how to solve (:class:`~.options.SolveOptions`; default: GA seed + IPOPT);
        overrides: single options by name, e.g. ``start="initial"``, ``rng_seed=1``.

    Returns:
        :class:`~capaman_nlp.records.Solution`; check ``.ok`` and ``.status``.
    """
    return solve_with_planner(problem, model, options, **overrides)[1]


def solve_with_planner(problem: Problem, model: str = "complete", options: SolveOptions | None = None,
                       **overrides: Any) -> tuple[Planner, Solution]:
    """:func:`solve`, also returning the :class:`~.ipopt.Planner` it built (to re-solve or
    to take sensitivities without building again).
    """
    opts = (options or SolveOptions()).replace(**overrides) if overrides else (options or SolveOptions())
    planner = Planner(problem, model, hessian=opts.hessian, nodes_per_span=opts.nodes_per_span,
                      ipopt=opts.ipopt)
    problem = planner.problem
    held = holding_violations(problem, model)
    if held:                        # proven infeasible: no solve can hold these poses
        info = SolverInfo(name="precheck", return_status="; ".join(held), build_time_s=planner.build_time,
                          solve_time_s=0.0)
        return planner, planner.solution(problem, *planner.nlp.initial_plan(problem), status=Status.INFEASIBLE,
                                         solver_info=info)
    if not opts.uses_ga:
        sol = planner.solve(guess=opts.guess, refine=opts.refine)
        sol.stages.append(sol.stage("ipopt", planner.build_time + sol.solver.solve_time_s,
                                    start="guess" if opts.guess is not None else "initial"))
        return planner, sol

    t0 = time.perf_counter()
    adapter, res = run_ga(planner.nlp, problem, opts.ga, opts.rng_seed, opts.progress)
    settings = dict(vars(opts.ga))
    ga_info = GAInfo(name="ga", return_status="feasible" if res.feasible else "no_feasible_individual",
                     build_time_s=planner.build_time, solve_time_s=res.time_s, settings=settings,
                     rng_seed=opts.rng_seed, generations=opts.ga.generations, evaluations=res.evaluations,
                     best_violation=res.violation, eval_time_s=res.eval_time_s,
                     timings={"build": planner.build_time, "ga": res.time_s})
    ga_sol = _verified_ga_plan(planner, problem, adapter, res, ga_info)
    ga_time = planner.build_time + (time.perf_counter() - t0)
    ga_stage = ga_sol.stage("ga", ga_time, evaluations=res.evaluations, feasible=res.feasible)
    ga_record = GARecord(history=res.history, settings=settings, rng_seed=opts.rng_seed,
                         evaluations=res.evaluations, time_s=res.time_s, eval_time_s=res.eval_time_s,
                         feasible=res.feasible, f=res.f)
    if opts.solver == "ga":
        ga_sol.stages.append(ga_stage)
        ga_sol.ga = ga_record
        return planner, ga_sol

    zs = ([res.best] if opts.start == "ga" else distinct_starts(adapter, res, opts.starts)) or [res.best]
    runs: list[Solution] = []
    records: list[StartRecord] = []
    for k, z in enumerate(zs):
        t = time.perf_counter()
        s = planner.solve(guess=adapter.to_guess(z), refine=opts.refine)
        runs.append(s)
        iters = s.solver.iterations if isinstance(s.solver, IpoptInfo) else 0
        records.append(StartRecord(start=k, ga_f=float(adapter.evaluate(z[None, :])[0][0]), status=s.status,
                                   f=s.optimal.f, iterations=iters, time_s=time.perf_counter() - t))
    ok = [s for s in runs if s.ok]
    best = min(ok or runs, key=lambda s: s.optimal.f)
    ipopt_time = sum(r.time_s for r in records)
    # GA + IPOPT is never reported worse than the GA alone: keep the GA's plan if IPOPT
    # failed, or ended higher, from its start (IPOPT is not monotone in f).
    kept = best
    if ga_sol.ok and (not best.ok or best.optimal.f > ga_sol.optimal.f):
        kept = ga_sol
    kept.stages.extend([ga_stage, best.stage("ipopt", ipopt_time, start=opts.start, starts=len(zs))])
    kept.solver.timings = {**kept.solver.timings, "ga": res.time_s}
    kept.ga = ga_record
    kept.kept = "ga" if kept is ga_sol else "ipopt"
    if opts.start == "multistart":
        kept.multistart = records
    return planner, kept


GA_VERIFY_CANDIDATES = 20


def _verified_ga_plan(planner: Planner, problem: Problem, adapter: CapamanGA, res: GAResult,
                      info: GAInfo) -> Solution:
    """The GA's plan: its best individual, or, when that one leaves a torque or stroke
    limit between the constraint points (the GA sees the limits only there), the best of
    the next feasible individuals that passes the fine-grid verification.
    """
    status = Status.FEASIBLE if res.feasible else Status.INFEASIBLE
    best = planner.solution(problem, *adapter.to_guess(res.best), status=status, solver_info=info)
    if best.ok or not res.feasible:
        return best
    for k, (z, v) in enumerate(zip(res.population[:GA_VERIFY_CANDIDATES], res.pop_violation)):
        if v > 0:
            break
        cand = planner.solution(problem, *adapter.to_guess(z), status=status, solver_info=info)
        if cand.ok:
            cand.solver = dataclasses.replace(
                info, picked_rank=k, note="the best individual left a limit between constraint points; "
                "this is the best one that passes the fine-grid check")
            return cand
    return best
