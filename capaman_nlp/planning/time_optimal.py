"""Minimum time under kinematic limits, solved exactly by a few linear programs.

The problem (one rest-to-rest move, f = K2 Tt/T0): the smallest T in [tmin, tmax] and
control points p_i (n,) of each leg i, the ``f`` first and last fixed by the ends, with

    |alpha_i'|   = |B1(u) p_i| / T   <= v_i   for every u in [0, 1],
    |alpha_i''|  = |B2(u) p_i| / T^2 <= a_i   (at the knots: alpha'' is piecewise linear),
    |alpha_i'''| = |D3 p_i| / T^3    <= j_i   (per span: exact for the cubic),
    lo_i <= p_i <= hi_i                       (the crank box on the control points),

u = t / T. The legs share only T, so T* = max_i T_i*, each leg's own minimum. For a fixed
T every row of a leg is linear in p_i, and its feasible set only grows with T, so T_i* is
the root of the decreasing function

    g_i(T) = min over p_i, s of s   subject to   row_r(p_i) <= lim_r (T^k_r + s T_ref^k_r),

the least relative excess a plan of the leg must accept at T (k_r = 1, 2, 3 for the
velocity, acceleration and jerk rows). LP duality with the optimal duals y_r <= 0 at T_k
gives, for every T,

    g_i(T) >= L(T) = g_i(T_k) + sum_r y_r lim_r (T^k_r - T_k^k_r) / nu_r

(nu_r the row's norm), a decreasing cubic, so its root T_{k+1} satisfies
T_k < T_{k+1} <= T_i*: steps from below that never overshoot and end at T_i* (a dual
vertex serves once; a handful of LPs). Each LP differs from the last in its row bounds,
so HiGHS re-solves from the last basis (:mod:`.linear_program`; the rows are
:mod:`.limit_rows`', the models and each leg's solves :mod:`.leg_programs`'). A leg is stepped only
from the largest time found so far, and not at all when it already fits there.

Velocity holds at sample points (the knots and :data:`.limit_rows.VELOCITY_SAMPLES` of
each span). Once g_i(T) = 0 the exact largest |alpha_i'| of every span (a quadratic's
vertex) is checked; a vertex over the limit by more than :data:`.leg_programs.CUT_TOL`
joins the samples with its neighbours (a cut) and the steps resume from T, still a lower
bound. At T* each leg's plan is the one that minimises its s (the most relative margin it
can keep), and T is stretched by the exact worst ratio (of the velocities, the square root
of the accelerations', the cube root of the jerks'), which makes the plan feasible to
round-off: T <= T_lower (1 + CUT_TOL), T_lower proven.

The dynamic limits (torques, strokes, reach, motors) are not rows here: the planner checks
the plan on the model's fine grid and solves the NLP where one of them binds.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..problem import Problem
from .leg_programs import G_TOL, Binding, Leg, legs_of
from .limit_rows import KINDS
from .linear_program import LPResult

__all__ = ["Binding", "TimeOptimalPlan", "plan_min_time", "time_optimal_eligible"]

#: Rounds of cuts per leg and time; past them T is stretched all the same (exactly
#: feasible, the gap to the lower bound then over CUT_TOL, and reported).
MAX_CUT_ROUNDS = 12


@dataclass(frozen=True)
class TimeOptimalPlan:
    """The answer: ``control_points`` (3, n) [rad], ``travel_time`` T [s], ``lower_bound``
    [s] (proven: no plan of these limits is faster), ``status`` (``optimal``,
    ``infeasible``: even tmax is too short, or ``failed``), the LPs solved, the velocity
    rows cut in, the LP backend, and the rows that bind.
    """

    control_points: np.ndarray
    travel_time: float
    lower_bound: float
    status: str
    lps: int
    cuts: int
    backend: str
    binding: list[Binding] = field(default_factory=list)


def time_optimal_eligible(problem: Problem) -> bool:
    """Whether ``problem`` is a minimum-time move this module solves: weights (0, K2 > 0, 0),
    one machine, a single rest-to-rest move of a cubic, some finite kinematic limit, and
    ends inside the crank box.
    """
    K = problem.objective.weights
    lim = problem.alpha_limits_rad
    ends = np.stack([problem.start_rad, problem.end_rad], axis=1)
    return (
        K[0] == 0.0
        and K[2] == 0.0
        and K[1] > 0.0
        and len(problem.machines) == 1
        and not problem.is_task
        and problem.trajectory.degree == 3
        and any(np.isfinite(problem.kinematic_limits(k)).any() for k in KINDS)
        and bool(np.all((ends >= lim[:, :1]) & (ends <= lim[:, 1:])))
    )


def _lower_bound(problem: Problem) -> float:
    """A time no plan beats [s]: rest to rest over d_i = |alpha_i(Tt) - alpha_i(0)| needs
    d/v, 2 sqrt(d/a) and (c d/j)^(1/3) (c = 32 with a = 0 ends, 12 without).
    """
    d = np.abs(problem.end_rad - problem.start_rad)
    c = 32.0 if problem.trajectory.fixed_ends == 3 else 12.0
    v, a, j = (problem.kinematic_limits(k) for k in KINDS)
    bounds = np.concatenate([d / v, 2.0 * np.sqrt(d / a), np.cbrt(c * d / j)])
    return float(bounds.max())


def _leg_time(leg: Leg, T: float, tmax: float) -> tuple[float, LPResult, str, int]:
    """(T_leg, LP, status, cuts): the leg's own minimum time from ``T`` up, exact in its
    velocity maxima to CUT_TOL (cuts, module doc); ``fits`` when it fits at T as sampled
    (its plan there is checked with the others', :func:`_plans_at`).
    """
    cuts = 0
    T = max(T, leg.floor())
    r = leg.solve(T)
    if T > tmax * (1 + 1e-12):  # the rows the ends alone fix need more than tmax
        return T, r, "infeasible", 0
    if r.ok and r.cost < -G_TOL:
        return T, r, "fits", 0
    T, r, status = leg.lowest(T, tmax, r)
    for _ in range(MAX_CUT_ROUNDS):
        if status != "optimal" or not (added := leg.cut(leg.control_points(r.x), T)):
            break
        cuts += added
        T, r, status = leg.lowest(T, tmax)
    return T, r, status, cuts


def _plan_at(leg: Leg, T: float, r: LPResult | None) -> tuple[np.ndarray, LPResult, int]:
    """(control points, LP, cuts): the leg's plan of least s at ``T`` (``r`` when it is
    already that LP), cut until its exact velocity maxima hold to CUT_TOL.
    """
    r = leg.solve(T) if r is None else r
    cuts = 0
    for _ in range(MAX_CUT_ROUNDS):
        if not (r.ok and (added := leg.cut(leg.control_points(r.x), T))):
            break
        cuts += added
        r = leg.solve(T)
    return leg.control_points(r.x), r, cuts


def _at_limit(legs: list[Leg], T: float) -> tuple[np.ndarray | None, str, float]:
    """(plans, status, lower bound [s]) at the upper time limit ``T`` when the stretch would
    pass it: each leg cut until its exact maxima hold to 1e-9 (``optimal``), or its LP no
    longer fits at T (a proof, ``infeasible``, the bound one step past T), or neither within
    MAX_CUT_ROUNDS (``failed``).
    """
    cps = []
    for leg in legs:
        r = leg.solve(T)
        for _ in range(MAX_CUT_ROUNDS):
            if not r.ok:
                return None, "failed", T
            if r.cost > G_TOL:
                return None, "infeasible", leg._step(r, T)
            cp = leg.control_points(r.x)
            if leg.ratio(cp, T) <= 1.0 + 1e-9 or not leg.cut(cp, T, tol=0.0):
                break
            r = leg.solve(T)
        if leg.ratio(cp, T) > 1.0 + 1e-9:
            return None, "failed", T
        cps.append(cp)
    return np.array(cps), "optimal", T


def _legs_at(
    legs: list[Leg], T: float, tmax: float, order: list[int], binding: dict[int, list[Binding]]
) -> tuple[float, str, int, dict[int, list[Binding]]]:
    """(T*, status, cuts, the binding rows of each leg that binds, from ``binding`` on): each
    leg in ``order`` steps T up from ``T`` when it does not fit there (module doc).
    """
    status, cuts = "optimal", 0
    for i in order:
        Ti, r, st, c = _leg_time(legs[i], T, tmax)
        cuts += c
        if st not in ("optimal", "fits"):
            return max(T, Ti), st, cuts, binding
        if st == "optimal":  # the leg binds at Ti: legs that bound a shorter T no longer do
            binding = dict(binding) if Ti <= T * (1 + 1e-12) else {}
            binding[i] = legs[i].binding(r, Ti)
        T = max(T, Ti)
    return T, status, cuts, binding


def plan_min_time(problem: Problem, backend: str | None = None) -> TimeOptimalPlan:
    """The minimum-time plan of an eligible ``problem`` (:func:`time_optimal_eligible`)
    under its kinematic limits, crank box and time limits (module doc); ``backend`` of the
    LPs (:data:`.linear_program.BACKENDS`, default ``highspy`` where installed).

    The legs are taken longest move first; a leg steps T up only when it does not fit at
    the largest T so far. Then every leg's plan at T is cut to exactness; a leg that no
    longer fits steps T up again (rare). Where the final stretch would pass tmax, the plans
    at tmax are cut further instead (:func:`_at_limit`). Where legs tie, each one's dT*/d(limit)
    is its own share: divided by the number of legs that bind (a subgradient, as IPOPT's
    multipliers split it), so that the rows of a limit common to them sum to its derivative.
    """
    tmin, tmax = problem.limits.time
    T = max(tmin, (1.0 - 1e-9) * _lower_bound(problem))
    legs = legs_of(problem, max(T, 1e-3), backend)
    pending = [
        int(i) for i in np.argsort(-np.abs(problem.end_rad - problem.start_rad), kind="stable")
    ]
    status, cuts = "optimal", 0
    cp: np.ndarray | None = None  # the initial trajectory's unless a round plans
    binding: dict[int, list[Binding]] = {}
    for _ in range(MAX_CUT_ROUNDS):  # a leg the cuts at T* made too slow steps T up again
        T, status, c, binding = _legs_at(legs, T, tmax, pending, binding)
        cuts += c
        if status != "optimal":
            break
        plans = [_plan_at(leg, T, leg.fresh(T)) for leg in legs]
        cuts += sum(c for _, _, c in plans)
        cp = np.array([p for p, _, _ in plans])
        pending = [i for i, (_, r, _) in enumerate(plans) if not (r.ok and r.cost <= G_TOL)]
        if not pending:
            break
    lower = T
    if status == "optimal" and cp is not None:  # cp: the plans of the last round
        T *= max(1.0, *(leg.ratio(cp[i], T) for i, leg in enumerate(legs)))
        if T > tmax * (1 + 1e-12):
            at, status, bound = _at_limit(legs, tmax)
            T, lower = tmax, bound if status == "infeasible" else lower
            cp = at if at is not None else cp
    share = 1.0 / max(len(binding), 1)
    rows = [replace(b, dT_dlimit=b.dT_dlimit * share) for i in sorted(binding) for b in binding[i]]
    if status == "optimal" and not rows and lower <= tmin:
        rows = [Binding("time", -1, "lo", 0.0, -1, 1.0, 0.0)]
    return TimeOptimalPlan(
        control_points=problem.initial_control_points_rad if cp is None else cp,
        travel_time=float(T),
        lower_bound=float(lower),
        status=status,
        lps=sum({id(leg.lp): leg.lp.solves for leg in legs}.values()),
        cuts=cuts,
        backend=legs[0].lp.backend,
        binding=rows if status == "optimal" else [],
    )
