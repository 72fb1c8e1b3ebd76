"""Row scaling of the path constraints: one scale per leg and group.

IPOPT's tolerances are absolute in the scaled rows, so a row is scaled by the size of its
own leg's limit. A scale shared by the three legs (the largest limit of any leg) would
make a tight limit on one leg invisible: with ``limits.torque: [[-1e12, 1e12], [-0.6, 0.6],
...]`` the second leg's bound became 6e-13 in scaled units, below every tolerance, and a
plan breaking it by 0.16 N m was called optimal.

The scale of leg i is the smallest nonzero finite magnitude among its bounds (so a
symmetric limit [-L, L] scales by L, and [-0.6, 1e12] by 0.6); a leg without a finite
bound takes the largest scale of the other legs, or a physical size of the quantity
when no leg is limited.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..problem import Problem
from .parameters import MOTOR_GROUPS

#: The groups scaled per leg by their limits, and the problem's limits of each.
KINEMATIC = {"velocity": "velocity", "acceleration": "acceleration", "jerk_limit": "jerk"}


def leg_scales(limits: np.ndarray, fallback: float) -> np.ndarray:
    """(3,) scale per leg of ``limits`` (3,) magnitudes or (3, 2) [lo, hi] pairs: the
    smallest nonzero finite |bound| of the leg; legs with none take the largest scale of
    the others, or ``fallback`` (> 0) when no leg has one.
    """
    mags = np.abs(np.asarray(limits, dtype=float).reshape(3, -1))
    usable = np.where(np.isfinite(mags) & (mags > 0), mags, np.inf)
    out = usable.min(axis=1)
    known = out[np.isfinite(out)]
    return np.where(np.isfinite(out), out, known.max() if known.size else fallback)


def gravity_torque(problem: Problem) -> float:
    """Size of the crank torques [N m]: the weight of every body times the crank length."""
    mas = problem.masses
    weight = (mas.platform + 6 * mas.crank + 3 * mas.coupler + 3 * mas.bar) * problem.gravity
    return float(weight * problem.geometry.b)


def scales(problem: Problem) -> dict[str, np.ndarray]:
    """(3,) scale per leg of every path group that is scaled: torques [N m] and the
    kinematic and motor groups by their limits, strokes [m] by the stroke range.
    """
    stroke = float(max(abs(s) for s in problem.geometry.stroke))
    out = {
        "torque": leg_scales(problem.torque_limits, gravity_torque(problem)),
        "stroke": np.full(3, stroke),
        **{g: leg_scales(problem.kinematic_limits(k), 1.0) for g, k in KINEMATIC.items()},
    }
    if problem.actuators is not None:
        out.update({g: leg_scales(problem.motor_limits(g), 1.0) for g in MOTOR_GROUPS})
    return out


def per_leg(m: Any, scale: np.ndarray) -> Any:
    """``m`` (3, N) with row i divided by ``scale[i]`` (an elementwise division, so equal
    scales give the same numbers as dividing by one scalar).
    """
    return m / ca.repmat(ca.DM(np.asarray(scale, dtype=float)), 1, m.shape[1])
