"""Inverse kinematics of the platform centre: crank angles alpha that put P at a target.

The direct kinematics ``P(alpha)`` of :mod:`.kinematics` is closed-form and smooth
wherever the pose exists, so the inverse is Newton's method on the residual

    r(alpha) = P(alpha) - P*            [m], (3,),
    J(alpha) = dP/dalpha                [m/rad], (3, 3),
    d = -J^+ r,   alpha <- alpha + t d  (t = 1, 1/2, 1/4, ...),

with J taken by CasADi from the same graph as P (one source of truth, no hand-derived
derivative). ``J^+`` is the least-squares (pseudo-)inverse, which is the Newton step
J^-1 r wherever J is regular. A step is accepted only if the new pose exists
(both ``reach`` margins > 0) and ``|r|`` falls by the Armijo fraction ``1 - 1e-4 t``; a
step is first shortened to at most ``MAX_STEP`` rad on any crank, so one iteration never
jumps across the workspace. Near the solution t = 1 is accepted and the residual falls
quadratically.

Branches. J is singular at the home pose (all alpha_i = 90 deg: there dz_P/dalpha = 0,
the height is at its maximum b + h) and on a surface through the prototype's crank box,
so a target P may have several crank solutions (one per side of that surface). Newton
finds the one its seed leads to; :func:`inverse_kinematics` runs every seed and keeps,
among the admissible solutions, the one nearest (in crank space) the seed nearest to the
target (in platform space). A seed exactly at home is a stationary point of |r|^2 for a
target straight below it: give a seed off the singular pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import InverseKinematicsError
from .kinematics import pose_expressions
from .machine import N_PARAM, parameters_of, unpack

__all__ = [
    "MAX_STEP",
    "LIMIT_TOL",
    "NewtonRun",
    "position_function",
    "newton",
    "inverse_kinematics",
]

#: Largest change of any crank angle in one Newton iteration [rad].
MAX_STEP = 0.25
#: A solution this close outside a crank limit [rad] or a stroke limit [m] is admitted
#: (round-off of a target taken at the limit); its crank angles are clipped into the box.
LIMIT_TOL = 1e-10
_ARMIJO = 1e-4
_HALVINGS = 40


@cache
def position_function() -> ca.Function:
    """``ik(alpha[3], p[13]) -> (P[3], J[3x3], s[3], reach[2])`` as an SX Function.

    P (3,) [m] and the strokes s (3,) [m] come from :func:`.kinematics.pose_expressions`,
    J = dP/dalpha (3, 3) [m/rad] is its exact Jacobian, ``reach`` (2,) the two margins
    that are positive exactly where the pose exists.
    """
    alpha, p = ca.SX.sym("alpha", 3), ca.SX.sym("p", N_PARAM)
    P, _, s, reach = pose_expressions(alpha, p)
    return ca.Function(
        "platform_position",
        [alpha, p],
        [P, ca.jacobian(P, alpha), s, reach],
        ["alpha", "p"],
        ["P", "J", "s", "reach"],
    )


def _evaluate(
    p: np.ndarray, alpha: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    P, J, s, reach = position_function()(alpha, p)
    return np.array(P).ravel(), np.array(J), np.array(s).ravel(), np.array(reach).ravel()


@dataclass
class NewtonRun:
    """One Newton solve from one seed.

    Attributes:
        alpha: (3,) last iterate [rad] (the solution when ``converged``).
        converged: ``|P(alpha) - P*| <= tol``.
        residuals: ``|r|`` [m] at the seed and after each accepted step.
        steps: step length t accepted at each iteration.
        reason: why it stopped without converging ("" when it converged).
    """

    alpha: np.ndarray
    converged: bool
    residuals: list[float] = field(default_factory=list)
    steps: list[float] = field(default_factory=list)
    reason: str = ""

    @property
    def iterations(self) -> int:
        """Newton steps taken."""
        return len(self.steps)


def _exists(reach: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(reach)) and np.all(reach > 0.0))


def newton(
    machine: Any, target_P: Any, seed: Any, *, tol: float = 1e-12, max_iter: int = 50
) -> NewtonRun:
    """Damped Newton for ``P(alpha) = target_P`` from one seed (see the module doc).

    Args:
        machine: a problem (anything with ``model_parameters``) or the (13,) vector.
        target_P: (3,) platform centre [m] in the base frame.
        seed: (3,) starting crank angles [rad]; its pose must exist.
        tol: convergence tolerance on ``|P(alpha) - target_P|`` [m]; keep it above the
            round-off of P (about 1e-16 m for the prototype).
        max_iter: at most this many Newton steps.

    Returns:
        A :class:`NewtonRun` (it does not raise on failure; ``reason`` says why).
    """
    p = parameters_of(machine)
    target = np.asarray(target_P, dtype=float).reshape(3)
    alpha = np.asarray(seed, dtype=float).reshape(3).copy()
    P, J, _, reach = _evaluate(p, alpha)
    if not _exists(reach):
        return NewtonRun(alpha, False, reason="the seed pose does not exist")
    r = P - target
    run = NewtonRun(alpha, False, [float(np.linalg.norm(r))])
    while run.residuals[-1] > tol:
        if run.iterations >= max_iter:
            run.reason = (
                f"no convergence in {max_iter} iterations (|r| = {run.residuals[-1]:.3g} m)"
            )
            return run
        d = np.linalg.lstsq(J, -r, rcond=1e-13)[0]
        d *= min(1.0, MAX_STEP / max(float(np.max(np.abs(d))), 1e-300))
        t, norm = 1.0, run.residuals[-1]
        for _ in range(_HALVINGS):
            trial = alpha + t * d
            P, J_t, _, reach = _evaluate(p, trial)
            r_t = P - target
            if _exists(reach) and np.linalg.norm(r_t) <= (1.0 - _ARMIJO * t) * norm:
                break
            t *= 0.5
        else:
            run.reason = (
                f"stalled at |r| = {norm:.3g} m (no step decreases it: a local minimum of |r| "
                f"or the edge of the workspace)"
            )
            return run
        alpha, J, r = trial, J_t, r_t
        run.alpha = alpha
        run.residuals.append(float(np.linalg.norm(r)))
        run.steps.append(t)
    run.converged = True
    return run


def _deg(alpha: np.ndarray) -> list[float]:
    return [round(float(np.degrees(a)), 6) for a in alpha]


def _violation(
    p: np.ndarray,
    alpha: np.ndarray,
    alpha_limits: np.ndarray | None,
    stroke: tuple[float, float] | None,
) -> tuple[str, str]:
    """("", "") when admissible, else (kind, reason) of the first violated limit."""
    if alpha_limits is not None:
        for i, (lo, hi) in enumerate(alpha_limits):
            if not lo - LIMIT_TOL <= alpha[i] <= hi + LIMIT_TOL:
                return "alpha_limits", (
                    f"the solution {_deg(alpha)} deg puts crank {i + 1} at "
                    f"{np.degrees(alpha[i]):.6g} deg, outside its limits "
                    f"[{np.degrees(lo):.6g}, {np.degrees(hi):.6g}] deg"
                )
    if stroke is not None:
        s = _evaluate(p, alpha)[2]
        lo, hi = stroke
        for i in range(3):
            if not lo - LIMIT_TOL <= s[i] <= hi + LIMIT_TOL:
                return "stroke", (
                    f"the solution {_deg(alpha)} deg needs slider stroke {i + 1} = "
                    f"{s[i]:.6g} m, outside the stroke range [{lo:.6g}, {hi:.6g}] m"
                )
    return "", ""


def _height_check(p: np.ndarray, target: np.ndarray) -> None:
    """P* above z_max = b + h (every crank upright) has no solution at all."""
    q = unpack(p)
    z_max = float(q["b"] + q["h"])
    if target[2] > z_max:
        raise InverseKinematicsError(
            target,
            f"z = {target[2]:.6g} m is above the reachable height b + h = {z_max:.6g} m",
            "height",
        )


def inverse_kinematics(
    machine: Any,
    target_P: Any,
    seeds: Any,
    *,
    alpha_limits: Any = None,
    stroke: Sequence[float] | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> np.ndarray:
    """Crank angles alpha (3,) [rad] with ``P(alpha) = target_P`` (3,) [m].

    Newton (:func:`newton`) runs from every seed, in order of the seeds' platform-space
    distance ``|P(seed) - target_P|``. Of the converged solutions, those within
    the limits are admissible, and the one nearest (Euclidean, crank space) to the first
    seed tried is returned, clipped into ``alpha_limits`` by at most ``LIMIT_TOL``.

    Args:
        machine: a problem (anything with ``model_parameters``) or the (13,) vector.
        target_P: (3,) platform centre [m].
        seeds: (3,) or (k, 3) candidate starting poses [rad] (the nearest known poses).
        alpha_limits: optional (3, 2) crank-angle limits [rad], rows (lo, hi).
        stroke: optional (lo, hi) slider stroke range [m], for every leg.
        tol, max_iter: as in :func:`newton`.

    Raises:
        InverseKinematicsError: ``kind`` "height" when the target is above the reachable
            height b + h, "unreachable" when no seed converges, "alpha_limits" or "stroke" when
            every solution found violates that limit (the reason names the crank or
            slider, its value and the limit).
    """
    p = parameters_of(machine)
    target = np.asarray(target_P, dtype=float).reshape(3)
    if not np.all(np.isfinite(target)):
        raise InverseKinematicsError(
            target, "the target must be three finite numbers [m]", "unreachable"
        )
    seed_rows = np.atleast_2d(np.asarray(seeds, dtype=float))
    if seed_rows.ndim != 2 or seed_rows.shape[1] != 3 or len(seed_rows) == 0:
        raise ValueError(f"seeds must be (3,) or (k, 3) crank angles, got shape {np.shape(seeds)}")
    limits = None if alpha_limits is None else np.asarray(alpha_limits, dtype=float).reshape(3, 2)
    box = None if stroke is None else (float(stroke[0]), float(stroke[1]))
    _height_check(p, target)
    distance = [np.linalg.norm(_evaluate(p, s)[0] - target) for s in seed_rows]
    order = sorted(range(len(seed_rows)), key=lambda k: (not np.isfinite(distance[k]), distance[k]))
    runs = [newton(p, target, seed_rows[k], tol=tol, max_iter=max_iter) for k in order]
    solutions = [r.alpha for r in runs if r.converged]
    if not solutions:
        raise InverseKinematicsError(
            target,
            f"no crank angles reach it: Newton from the nearest of "
            f"{len(runs)} seed(s) {_deg(seed_rows[order[0]])} deg: {runs[0].reason}",
            "unreachable",
        )
    first = seed_rows[order[0]]
    solutions.sort(key=lambda a: float(np.linalg.norm(a - first)))
    verdicts = [_violation(p, a, limits, box) for a in solutions]
    for a, (kind, _) in zip(solutions, verdicts):
        if not kind:
            return a if limits is None else np.clip(a, limits[:, 0], limits[:, 1])
    kind, reason = verdicts[0]
    raise InverseKinematicsError(target, reason, kind, solutions[0])
