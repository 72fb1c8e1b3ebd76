"""The planning strategies behind ``solve``: IPOPT from the initial trajectory, from the
GA's best individual, from several GA individuals (multistart), or the GA alone.

Each strategy is a composition of the same parts: one :class:`~.planner.Planner` (one
built NLP, one IPOPT instance) and :func:`~.seeding.run_ga`. The stages
are recorded in ``Solution.stages`` (f, E, Tt, J and wall time of each), so GA alone and
GA + IPOPT can be read side by side.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.bspline import refit
from ..problem import Problem
from ..records import GAHistory, GAInfo, IpoptInfo, Solution, SolverInfo, Stage, StartRecord, Status
from .ga import GARun
from .lp_solution import lp_solution
from .options import SolveOptions
from .planner import Planner
from .prechecks import holding_violations
from .seeding import CapamanGA, distinct_starts, run_ga
from .time_optimal import time_optimal_eligible


def solve(
    problem: Problem, model: str = "complete", options: SolveOptions | None = None, **overrides: Any
) -> Solution:
    """Plan the optimal trajectory of ``problem`` (eq. 15).

    Args:
        problem: a validated problem; model: ``"simplified"`` or ``"complete"``.
        options: how to solve (:class:`~.options.SolveOptions`; default: GA seed + IPOPT);
        overrides: single options by name, e.g. ``start="initial"``, ``rng_seed=1``.

    Returns:
        :class:`~capaman_nlp.records.Solution`; check ``.ok`` and ``.status``.
    """
    opts = _options(options, overrides)
    if not _linear(problem, opts):
        return solve_with_planner(problem, model, opts)[1]
    sol = lp_solution(problem, model, opts.nodes_per_span)
    stage = sol.stage("lp", sol.solver.solve_time_s)
    if sol.status in (Status.OPTIMAL, Status.INFEASIBLE):
        sol.stages.append(stage)
        return sol
    if sol.status == Status.LIMIT_VIOLATED:
        # a limit the LPs leave out binds: the full NLP, from their plan (the kinematic NLP
        # would only find that plan again)
        plan = (sol.control_points, sol.travel_time)
        full = solve_with_planner(problem, model, opts.replace(transcription="full", guess=plan))[1]
        if isinstance(full.solver, IpoptInfo):
            full.solver.transcription = "linear, then full"
    else:  # the LPs failed: IPOPT's route, from the start
        full = solve_with_planner(problem, model, opts.replace(transcription="auto"))[1]
    full.stages.insert(0, stage)
    return full


def _options(options: SolveOptions | None, overrides: dict[str, Any]) -> SolveOptions:
    """``options`` (default :class:`~.options.SolveOptions`) with ``overrides`` applied."""
    opts = options or SolveOptions()
    return opts.replace(**overrides) if overrides else opts


def _linear(problem: Problem, opts: SolveOptions) -> bool:
    """Whether to plan by linear programs (:mod:`.time_optimal`): ``transcription`` auto or
    linear, no guess, not the GA alone, and a minimum-time move.

    Raises:
        ProblemError: for ``transcription="linear"`` on a problem that is not one.
    """
    if opts.transcription not in ("auto", "linear") or opts.guess is not None:
        return False
    eligible = opts.solver == "ipopt" and time_optimal_eligible(problem)
    if opts.transcription == "linear" and not eligible:
        raise ProblemError(
            "transcription",
            "linear",
            "needs a minimum-time move: weights (0, K2 > 0, 0), one machine, a single move of "
            "a cubic with a kinematic limit, ends inside the crank box, and solver 'ipopt'",
        )
    return eligible


def solve_with_planner(
    problem: Problem, model: str = "complete", options: SolveOptions | None = None, **overrides: Any
) -> tuple[Planner, Solution]:
    """:func:`solve`, also returning the :class:`~.planner.Planner` it built (to re-solve or
    to take sensitivities without building again). The steps: build; prove infeasibility
    where the rest poses cannot be held (no solve then); IPOPT from the initial trajectory
    or a guess, or the GA's stage and then IPOPT from one or several of its individuals.
    """
    opts = _options(options, overrides)
    planner = Planner(
        problem,
        model,
        hessian=opts.hessian,
        nodes_per_span=opts.nodes_per_span,
        ipopt=opts.ipopt,
        transcription="auto" if opts.transcription == "linear" else opts.transcription,
    )
    problem = planner.problem
    held = holding_violations(problem, model)
    if held:
        return planner, _proven_infeasible(planner, problem, held)
    if opts.start == "coarse" and opts.guess is None and opts.solver == "ipopt":
        return planner, _coarse_to_fine(planner, problem, model, opts)
    if not opts.uses_ga:
        sol = planner.solve(guess=opts.guess, refine=opts.refine)
        sol.stages.append(
            sol.stage(
                "ipopt",
                planner.build_time + sol.solver.solve_time_s,
                start="guess" if opts.guess is not None else "initial",
            )
        )
        return planner, sol
    ga = _ga_stage(planner, problem, opts)
    if opts.solver == "ga":
        ga.solution.stages.append(ga.stage)
        ga.solution.ga = ga.record
        return planner, ga.solution
    return planner, _ipopt_from_ga(planner, opts, ga)


#: Control points of the coarse solve of ``start="coarse"``.
COARSE_POINTS = 8


def _coarse_to_fine(planner: Planner, problem: Problem, model: str, opts: SolveOptions) -> Solution:
    """IPOPT from the plan of the same move with :data:`COARSE_POINTS` control points, refitted
    to the problem's n (:func:`~capaman_nlp.model.bspline.refit`: least squares, exact where
    the knots nest), so the fine solve starts near its optimum. A task, or a problem with
    no more than that many points, starts from its initial trajectory.
    """
    t = problem.trajectory
    nc = max(COARSE_POINTS, 2 * t.fixed_ends + 1, t.degree + 1)
    if problem.is_task or t.control_points <= nc:
        sol = planner.solve(refine=opts.refine)
        sol.stages.append(
            sol.stage("ipopt", planner.build_time + sol.solver.solve_time_s, start="initial")
        )
        return sol
    t0 = time.perf_counter()
    small = problem.replace(
        {"trajectory.control_points": nc, "trajectory.initial_control_points_deg": None}
    )
    coarse = Planner(
        small,
        model,
        hessian=opts.hessian,
        nodes_per_span=opts.nodes_per_span,
        ipopt=opts.ipopt,
        transcription=opts.transcription,
    ).solve(refine=opts.refine)
    coarse_time = time.perf_counter() - t0
    start = (
        (
            refit(np.asarray(coarse.control_points), t.degree, t.control_points, t.fixed_ends),
            coarse.travel_time,
        )
        if coarse.status in (Status.OPTIMAL, Status.ACCEPTABLE, Status.LIMIT_VIOLATED)
        else None
    )
    sol = planner.solve(guess=start, refine=opts.refine)
    sol.stages += [
        coarse.stage("coarse", coarse_time, start="initial"),
        sol.stage(
            "ipopt",
            planner.build_time + sol.solver.solve_time_s,
            start="coarse" if start is not None else "initial",
        ),
    ]
    return sol


def _proven_infeasible(planner: Planner, problem: Problem, held: list[str]) -> Solution:
    """The initial trajectory, labelled infeasible by the precheck's sentences (no solve)."""
    info = SolverInfo(
        name="precheck",
        return_status="; ".join(held),
        build_time_s=planner.build_time,
        solve_time_s=0.0,
    )
    return planner.as_solution(
        problem, *planner.nlp.initial_plan(problem), status=Status.INFEASIBLE, solver_info=info
    )


@dataclasses.dataclass
class _GAStage:
    """What the GA's stage hands on: its verified plan, stage row and record, the adapter
    and the raw run (for IPOPT's starts).
    """

    solution: Solution
    stage: Stage
    record: GAHistory
    adapter: CapamanGA
    run: GARun


def _ga_stage(planner: Planner, problem: Problem, opts: SolveOptions) -> _GAStage:
    """Run the GA on the planner's NLP and verify its plan (:func:`_verified_ga_plan`)."""
    t0 = time.perf_counter()
    adapter, res = run_ga(planner.nlp, problem, opts.ga, opts.rng_seed, opts.progress)
    settings = dict(vars(opts.ga))
    info = GAInfo(
        name="ga",
        return_status="feasible" if res.feasible else "no_feasible_individual",
        build_time_s=planner.build_time,
        solve_time_s=res.time_s,
        settings=settings,
        rng_seed=opts.rng_seed,
        generations=opts.ga.generations,
        evaluations=res.evaluations,
        best_violation=res.violation,
        eval_time_s=res.eval_time_s,
        timings={"build": planner.build_time, "ga": res.time_s},
    )
    sol = _verified_ga_plan(planner, problem, adapter, res, info)
    stage = sol.stage(
        "ga",
        planner.build_time + (time.perf_counter() - t0),
        evaluations=res.evaluations,
        feasible=res.feasible,
    )
    record = GAHistory(
        history=res.history,
        settings=settings,
        rng_seed=opts.rng_seed,
        evaluations=res.evaluations,
        time_s=res.time_s,
        eval_time_s=res.eval_time_s,
        feasible=res.feasible,
        f=res.f,
    )
    return _GAStage(sol, stage, record, adapter, res)


def _ipopt_from_ga(planner: Planner, opts: SolveOptions, ga: _GAStage) -> Solution:
    """IPOPT from the GA's best individual (or the ``opts.starts`` best distinct ones); the
    best result, or the GA's plan when IPOPT failed or ended higher (IPOPT is not monotone
    in f, and GA + IPOPT is never reported worse than the GA alone).
    """
    res, adapter = ga.run, ga.adapter
    zs = ([res.best] if opts.start == "ga" else distinct_starts(adapter, res, opts.starts)) or [
        res.best
    ]
    runs: list[Solution] = []
    records: list[StartRecord] = []
    for k, z in enumerate(zs):
        t = time.perf_counter()
        s = planner.solve(guess=adapter.to_guess(z), refine=opts.refine)
        runs.append(s)
        iters = s.solver.iterations if isinstance(s.solver, IpoptInfo) else 0
        records.append(
            StartRecord(
                start=k,
                ga_f=float(adapter.evaluate(z[None, :])[0][0]),
                status=s.status,
                f=s.optimal.f,
                iterations=iters,
                time_s=time.perf_counter() - t,
            )
        )
    best = min([s for s in runs if s.ok] or runs, key=lambda s: s.optimal.f)
    kept = best
    if ga.solution.ok and (not best.ok or best.optimal.f > ga.solution.optimal.f):
        kept = ga.solution
    ipopt_time = sum(r.time_s for r in records)
    kept.stages.extend(
        [ga.stage, best.stage("ipopt", ipopt_time, start=opts.start, starts=len(zs))]
    )
    kept.solver.timings = {**kept.solver.timings, "ga": res.time_s}
    kept.ga = ga.record
    kept.kept = "ga" if kept is ga.solution else "ipopt"
    if opts.start == "multistart":
        kept.multistart = records
    return kept


GA_VERIFY_CANDIDATES = 20


def _verified_ga_plan(
    planner: Planner, problem: Problem, adapter: CapamanGA, res: GARun, info: GAInfo
) -> Solution:
    """The GA's plan: its best individual, or, when that one leaves a torque or stroke
    limit between the constraint points (the GA sees the limits only there), the best of
    the next feasible individuals that passes the fine-grid verification.
    """
    status = Status.FEASIBLE if res.feasible else Status.INFEASIBLE
    best = planner.as_solution(
        problem, *adapter.to_guess(res.best), status=status, solver_info=info
    )
    if best.ok or not res.feasible:
        return best
    for k, (z, v) in enumerate(zip(res.population[:GA_VERIFY_CANDIDATES], res.pop_violation)):
        if v > 0:
            break
        cand = planner.as_solution(problem, *adapter.to_guess(z), status=status, solver_info=info)
        if cand.ok:
            cand.solver = dataclasses.replace(
                info,
                picked_rank=k,
                note="the best individual left a limit between constraint points; "
                "this is the best one that passes the fine-grid check",
            )
            return cand
    return best
