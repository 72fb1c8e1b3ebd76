"""Sensitivity of the optimum to the problem's parameters and limits.

At a KKT point (x*, lambda*) of  min f(x, p)  s.t.  lbg <= g(x, p) <= ubg,  lbx <= x <= ubx,
the first-order change of the optimal value with any problem number theta, while the
active set does not change, is (envelope theorem, the NLP sensitivity of f*):

    df*/dtheta = dL/dp . dp/dtheta  -  sum_i lambda_i dB_i/dtheta,
    L = f + lambda_g^T g,   B_i = ubg_i (or ubx_i) where lambda_i > 0, lbg_i (lbx_i) where < 0.

dL/dp comes from the NLP's own CasADi graph (reverse AD at the solution); dp/dtheta and
dB/dtheta are the derivatives of the problem-to-numbers mapping (``parameter_values``,
``bounds``), taken by central differences of that mapping alone (it is at most quadratic,
e.g. the default plate inertia M r_p^2 / 8), not of re-solves. So ``masses.platform``
includes its effect through the default platform inertia and through E0, and
``limits.alpha_deg.1.0`` adds up the multipliers of every control point it bounds.
theta is in the units of the problem file (deg for angles).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ProblemError
from ..planning.active import ACTIVE_TOL
from ..planning.planner import Planner
from ..planning.solving import solve_with_planner
from ..problem import Problem
from ..records import Sensitivity, Solution
from ..transcription import bounds, parameter_values
from ..units import unit_of
from .study import with_reference


def value_of(problem: Problem, key: str) -> float:
    """The number at dotted ``key`` of the resolved problem (``problem.to_dict()``)."""
    node: Any = problem.to_dict()
    try:
        for part in key.split("."):
            node = node[int(part)] if isinstance(node, list) else node[part]
    except (KeyError, IndexError, ValueError, TypeError):
        raise ProblemError(key, None, "no such problem key") from None
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ProblemError(key, node, "is not a number")
    return float(node)


def default_keys(problem: Problem) -> list[str]:
    """Every number a study may vary: masses, lengths, inertia, gravity, weights, T0, limits."""
    keys = [f"masses.{k}" for k in ("platform", "crank", "coupler", "bar", "payload")]
    keys += [f"geometry.{k}" for k in ("a", "b", "h", "r_p", "r_b")] + [
        "geometry.stroke.0",
        "geometry.stroke.1",
    ]
    keys += [f"platform_inertia.{i}" for i in range(3)] + ["gravity", "trajectory.initial_time"]
    keys += [f"objective.weights.{i}" for i in range(3)] + ["limits.time.0", "limits.time.1"]
    keys += [f"limits.alpha_deg.{i}.{j}" for i in range(3) for j in range(2)]
    if problem.limits.torque is not None:
        keys += [f"limits.torque.{i}.{j}" for i in range(3) for j in range(2)]
    return keys + actuator_keys(problem) + waypoint_keys(problem) + scenario_keys(problem)


def scenario_keys(problem: Problem) -> list[str]:
    """Every number a robust problem's scenarios set: ``scenarios.<i>.<machine key>`` of a
    list (list values by index), ``scenarios.ranges.<machine key>.0`` / ``.1`` of a box.
    """
    sc = problem.scenarios
    if sc is None:
        return []
    if sc.ranges is not None:
        return [f"scenarios.ranges.{k}.{j}" for k, _ in sc.ranges for j in (0, 1)]
    keys = []
    for i, entry in enumerate(sc.entries):
        for k, v in entry.changes:
            keys += (
                [f"scenarios.{i}.{k}.{j}" for j in range(len(v))]
                if isinstance(v, (list, tuple))
                else [f"scenarios.{i}.{k}"]
            )
    return keys


def waypoint_keys(problem: Problem) -> list[str]:
    """A task's waypoint coordinates (crank angles [deg] or platform point [m]) and dwells [s]."""
    keys = []
    for i, w in enumerate(problem.trajectory.waypoints):
        kind = "alpha_deg" if w.alpha_deg is not None else "platform_m"
        keys += [f"trajectory.waypoints.{i}.{kind}.{j}" for j in range(3)]
        if w.stop:
            keys.append(f"trajectory.waypoints.{i}.dwell_s")
    return keys


def actuator_keys(problem: Problem) -> list[str]:
    """Every number of the motors, per leg: gear ratio, rotor inertia, friction, torque
    constant, resistance, the regeneration efficiency (when one is given) and the limits.
    """
    act = problem.actuators
    if act is None:
        return []
    names = ["gear_ratio", "rotor_inertia", "viscous", "coulomb", "torque_constant", "resistance"]
    if act.regeneration != "none":
        names.append("regeneration")
    names += [f"limits.{k}" for k in (act.limits or {})]
    return [f"actuators.{k}.{i}" for k in names for i in range(3)]


class SensitivityModel:
    """dL/dp at a solution, for one planner (the Function is built once)."""

    def __init__(self, planner: Planner) -> None:
        nlp = planner.nlp
        self.planner = planner
        lam = ca.MX.sym("lam_g", nlp.g.shape[0])
        lag = nlp.f + ca.dot(lam, nlp.g)
        self.grad_p = ca.Function(
            "grad_p_lagrangian", [nlp.x, nlp.p, lam], [ca.gradient(lag, nlp.p)]
        )

    def _numbers(self, problem: Problem) -> list[np.ndarray]:
        nlp = self.planner.nlp
        return [
            parameter_values(problem, nlp.params),
            *bounds(problem, nlp.blocks, nlp.groups, nlp.scales),
        ]

    def of(
        self, sol: Solution, keys: list[str] | None = None, metrics: bool = True
    ) -> list[Sensitivity]:
        """Sensitivities of ``sol``'s optimum to ``keys`` (default: :func:`default_keys`).

        df*/dtheta by the envelope theorem (module doc); with ``metrics`` also dE*/dtheta,
        dTt*/dtheta and dJ*/dtheta of the optimal plan, by central differences of re-solves
        warm-started at the solution (step 1e-4 of the value; E, Tt and J are not the
        objective, so the envelope theorem does not give them).
        """
        if sol.kkt is None:
            raise ProblemError("solution", sol.status, "has no KKT data (not an IPOPT solution)")
        problem, kkt = sol.problem, sol.kkt
        keys = default_keys(problem) if keys is None else keys
        lam_x, lam_g = self._clean(kkt.lam_x, kkt.lam_g)
        # at the plan's own lifts: a pinned J = 0 (K3 = 0) or pm = 0 (eta = 1)
        # would give df*/dK3 = 0
        x = self.planner.nlp.tight(kkt.x, kkt.p)
        dLdp = np.array(self.grad_p(x, kkt.p, lam_g)).ravel()
        out = []
        for key in keys:
            v = value_of(problem, key)
            h = 1e-6 * max(abs(v), 1e-2)
            plus, minus, width = self._shifted(problem, key, v, h)
            with np.errstate(invalid="ignore"):  # inf - inf where a limit is absent
                dp, dlbx, dubx, dlbg, dubg = ((a - b) / width for a, b in zip(plus, minus))
            bound_x = np.where(lam_x > 0, dubx, dlbx)
            bound_g = np.where(lam_g > 0, dubg, dlbg)
            # inf - inf of an absent limit is nan: it cannot bind (lambda = 0 there)
            bx = np.where(lam_x != 0, bound_x, 0.0)
            bg = np.where(lam_g != 0, bound_g, 0.0)
            d = float(dLdp @ dp - np.nansum(lam_x * bx) - np.nansum(lam_g * bg))
            dE, dTt, dJ = self._metric_slopes(sol, key, v) if metrics else (float("nan"),) * 3
            out.append(
                Sensitivity(
                    key=key, value=v, df_dp=d, unit=unit_of(key), dE_dp=dE, dTt_dp=dTt, dJ_dp=dJ
                )
            )
        return out

    def _metric_slopes(self, sol: Solution, key: str, v: float) -> tuple[float, float, float]:
        """(dE*, dTt*, dJ*)/dtheta by central differences of warm-started re-solves (one-sided
        where one side is not a valid problem; nan where a re-solve fails).
        """
        h = 1e-4 * max(abs(v), 1e-2)
        guess = sol.plan
        ends = []
        for x in (v + h, v - h):
            try:
                s = self.planner.solve(sol.problem.replace({key: x}), guess=guess)
            except ProblemError:
                s = None
            ends.append((x, s.optimal) if s is not None and s.ok else None)
        if all(e is not None for e in ends):
            (xa, a), (xb, b) = ends  # type: ignore[misc]
        elif ends[0] is not None:
            (xa, a), (xb, b) = ends[0], (v, sol.optimal)
        elif ends[1] is not None:
            (xa, a), (xb, b) = (v, sol.optimal), ends[1]
        else:
            return float("nan"), float("nan"), float("nan")
        w = xa - xb
        return (a.E - b.E) / w, (a.Tt - b.Tt) / w, (a.J - b.J) / w

    def _clean(self, lam_x: np.ndarray, lam_g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Multipliers with the interior-point residue of inactive inequalities (|lambda|
        ~ mu / slack, about 1e-10 here) set to exactly zero; equality rows untouched.
        """
        nlp = self.planner.nlp
        lam_x = np.where(np.abs(lam_x) > ACTIVE_TOL, lam_x, 0.0)
        inequality = nlp.lbg != nlp.ubg  # every group but the power split
        lam_g = np.where(inequality & (np.abs(lam_g) <= ACTIVE_TOL), 0.0, lam_g)
        return lam_x, lam_g

    def _shifted(
        self, problem: Problem, key: str, v: float, h: float
    ) -> tuple[list[np.ndarray], list[np.ndarray], float]:
        """Numbers of the problem at v + h and v - h (one-sided where one is invalid)."""

        def at(x: float) -> list[np.ndarray] | None:
            try:
                return self._numbers(problem.replace({key: x}))
            except ProblemError:
                return None

        plus, minus = at(v + h), at(v - h)
        if plus is not None and minus is not None:
            return plus, minus, 2 * h
        here = self._numbers(problem)
        if plus is not None:
            return plus, here, h
        if minus is not None:
            return here, minus, h
        raise ProblemError(key, v, "cannot be moved either way without making the problem invalid")


def sensitivity(
    problem: Problem,
    model: str = "complete",
    keys: list[str] | None = None,
    fixed_reference: bool = True,
    metrics: bool = True,
    **solve_kw: Any,
) -> tuple[Solution, list[Sensitivity]]:
    """Solve ``problem`` and return (solution, sensitivities of the optimum for ``keys``).

    With ``fixed_reference`` (the default) E0 and J0 are held at the problem's own values
    (``objective.reference``), so a heavier machine shows a higher f*, not a re-normalised
    one. ``metrics``: also dE*, dTt*, dJ* per key (2 re-solves each).
    ``solve_kw`` go to :func:`capaman_nlp.solve` (for example ``start="initial"``).
    """
    if solve_kw.get("solver", "ipopt") != "ipopt":
        raise ProblemError("solver", solve_kw["solver"], "sensitivities need IPOPT's multipliers")
    for key in keys or []:
        value_of(problem, key)  # a bad key is an input error, before any solve
    if fixed_reference:  # perturbations compare machines, not their own E0, J0
        problem = with_reference(problem, model)
    # the full transcription: the multipliers of every limit, and the NLP the planner holds
    planner, sol = solve_with_planner(problem, model, **{"transcription": "full", **solve_kw})
    if sol.kkt is None:  # the GA's plan was kept: take IPOPT's KKT point from there
        sol = planner.solve(sol.problem, guess=sol.plan)
    return sol, SensitivityModel(planner).of(sol, keys, metrics=metrics)
