"""The :class:`~capaman_nlp.records.Solution` of a minimum-time move planned by linear
programs (:mod:`.time_optimal`), verified on the model's fine grid like any plan.

E is reported by the node quadrature the NLP uses (Gauss-Legendre, ``nodes_per_span``
nodes on every knot span, of the same integrand), so the report reads as the NLP's would:
f = K2 Tt/T0, E and J of the initial trajectory and of the plan. The binding limits come
with df*/d(limit) = (K2/T0) dT*/d(limit) from the LPs' duals (:class:`.time_optimal.Binding`).
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np

from ..model.actuators import actuator_parameters_of, motor_quantities, supply_power
from ..model.bspline import spline_of
from ..model.columns import columnwise
from ..model.dynamics import actuator_torques
from ..model.machine import parameters_of
from ..model.sampling import work_integrand
from ..problem import Problem
from ..records import ActiveConstraint, LPInfo, Metrics, Solution, Status
from ..transcription.compiled import loaded_node_function
from .time_optimal import Binding, TimeOptimalPlan, plan_min_time
from .verify import verify

__all__ = ["lp_solution", "node_energy"]

_UNITS = {"velocity": "1/(rad/s)", "acceleration": "1/(rad/s^2)", "jerk": "1/(rad/s^3)"}


@lru_cache(maxsize=32)
def _nodes(n: int, degree: int, per_span: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """(w, [A_0, A_1, A_2]): the Gauss-Legendre weights of ``per_span`` nodes on every knot
    span and the basis matrices of alpha, alpha', alpha'' (in u) there.
    """
    spline = spline_of(n, degree)
    u, w = spline.gauss_nodes(per_span)
    return w, spline.basis_matrices(u)[:3]


def node_energy(
    problem: Problem, model: str, control_points: np.ndarray, travel_time: float, per_span: int
) -> float:
    """E [J] of a single move by the NLP's node quadrature: Tt sum_k w_k e(u_k Tt), the
    Gauss-Legendre nodes u_k and weights w_k of ``per_span`` nodes on every knot span, e the
    integrand of ``objective.energy`` summed over the legs: the crank power tau alpha' (by the
    compiled node where the cache has it), or the motors' supply power with the NLP's
    smoothed Coulomb sign (``electrical``).
    """
    cp, T, mode = np.asarray(control_points), travel_time, problem.objective.energy
    w, (A0, A1, A2) = _nodes(cp.shape[1], problem.trajectory.degree, per_span)
    a, da, dda = cp @ A0.T, cp @ A1.T / T, cp @ A2.T / T**2
    node = loaded_node_function(model)
    if node is not None:
        y = columnwise(node, a, da, dda, parameters_of(problem))[0]
        power, tau = y[:3], y[3:6]
    else:
        tau = actuator_torques(problem, a, da, dda, model)
        power = tau * da
    if mode == "electrical":  # the supply power, with the NLP's smoothed Coulomb sign
        act = actuator_parameters_of(problem)
        supply = supply_power(act, motor_quantities(act, tau, da, dda)["power"])
        return float(T * np.sum(supply.sum(axis=0) * w))
    return float(T * np.sum(work_integrand(power, mode).sum(axis=0) * w))


def _metrics(problem: Problem, model: str, cp: np.ndarray, T: float, per_span: int) -> Metrics:
    """F = K2 Tt/T0 (K1 = K3 = 0), E by the node quadrature, Tt, J the exact peak jerk."""
    d3 = spline_of(cp.shape[1], 3).span_jerk_matrix()
    J = float(np.abs(cp @ d3.T).max()) / T**3
    f = problem.objective.weights[1] * T / problem.trajectory.initial_time
    return Metrics(f=float(f), E=node_energy(problem, model, cp, T, per_span), Tt=float(T), J=J)


def _active(problem: Problem, plan: TimeOptimalPlan) -> list[ActiveConstraint]:
    """The binding rows as :class:`~capaman_nlp.records.ActiveConstraint` (time order)."""
    scale = problem.objective.weights[1] / problem.trajectory.initial_time

    def one(b: Binding) -> ActiveConstraint:
        if b.kind == "time":
            return ActiveConstraint("limits.time.0", "time", None, "lo", "Tt", 0.0, scale, "1/s")
        t = b.u * plan.travel_time
        return ActiveConstraint(
            name=f"limits.{b.kind}.{b.leg}",
            kind=b.kind,
            leg=b.leg + 1,
            side=b.side,
            where=f"span {b.span + 1}" if b.kind == "jerk" else f"t = {t:.4f} s",
            multiplier=b.dual if b.side == "hi" else -b.dual,
            df_dlimit=scale * b.dT_dlimit,
            unit=_UNITS[b.kind],
        )

    return [one(b) for b in sorted(plan.binding, key=lambda b: (b.u, b.leg, b.side))]


def lp_solution(problem: Problem, model: str, per_span: int | None = None) -> Solution:
    """Plan an eligible minimum-time ``problem`` (:func:`.time_optimal.time_optimal_eligible`)
    by linear programs and verify it on the ``model``'s fine grid: status ``optimal`` when
    every limit holds there, ``limit_violated`` when a limit the LPs leave out (torques,
    strokes, reach, motors) is broken, ``infeasible`` when even the longest time allowed is
    too short (proven), ``failed`` otherwise.
    """
    nps = problem.transcription.nodes_per_span if per_span is None else per_span
    t0 = time.perf_counter()
    plan = plan_min_time(problem)
    t_lp = time.perf_counter() - t0
    cp, T = plan.control_points, plan.travel_time
    opt = _metrics(problem, model, cp, T, nps)
    t1 = time.perf_counter()
    ver = verify(problem, model, cp, T, opt.E)
    t_ver = time.perf_counter() - t1
    if plan.status == "optimal":
        status = Status.OPTIMAL if not ver.violated else Status.LIMIT_VIOLATED
    else:
        status = Status.INFEASIBLE if plan.status == "infeasible" else Status.FAILED
    info = LPInfo(
        name="lp",
        return_status=plan.status,
        build_time_s=0.0,
        solve_time_s=time.perf_counter() - t0,
        timings={"lp": t_lp, "verification": t_ver},
        lps=plan.lps,
        cuts=plan.cuts,
        lower_bound_s=plan.lower_bound,
        backend=plan.backend,
    )
    cp0, T0 = problem.initial_control_points_rad, problem.trajectory.initial_time
    spline = spline_of(cp.shape[1], 3)
    return Solution(
        problem=problem,
        model=model,
        status=status,
        solver=info,
        control_points=np.asarray(cp),
        travel_time=float(T),
        knots=spline.knots.copy(),
        degree=3,
        initial=_metrics(problem, model, cp0, T0, nps),
        optimal=opt,
        verification=ver,
        active_constraints=_active(problem, plan) if status == Status.OPTIMAL else [],
    )
