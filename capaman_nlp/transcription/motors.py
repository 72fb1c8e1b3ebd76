"""The motors in the NLP: electrical power at the quadrature nodes and the current,
voltage and motor-torque groups at the constraint points.

At the constraint points (columns of the basis matrices A[k]) the crank rates and
accelerations are alpha' = cp A1 / Tt and alpha'' = cp A2 / Tt^2; with the crank torques
of the node map, :func:`capaman_nlp.model.actuators.motor_quantities` (smoothed Coulomb
sign) gives tau_m, I, U and P per leg. Whether E integrates the mechanical or the
electrical power is the parameter ``electric`` (0 or 1), so one built NLP serves both:

    p_E = (1 - electric) tau alpha' + electric P,

split into pp - pm as the mechanical power is (:mod:`.nlp`), with (c+, c-) = (1, -eta)
per leg for the electrical energy.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..model.actuators import motor_quantities
from .parameters import MOTOR_GROUPS
from .scaling import per_leg


def leg_weighted(ce: Any, pos: Any, neg: Any) -> Any:
    """(3, N) c+_i pos + c-_i neg, with ``ce`` (3, 2) the per-leg (c+, c-)."""
    N = pos.shape[1]
    return ca.repmat(ce[:, 0], 1, N) * pos + ca.repmat(ce[:, 1], 1, N) * neg


def motor_terms(
    act: Any,
    electric: Any,
    dalpha: Any,
    ddalpha: Any,
    tau: Any,
    power: Any,
    scales: dict[str, np.ndarray],
) -> tuple[Any, dict[str, Any]]:
    """Energy power p_E (3, Nc) [W] and the scaled motor groups, each (3, Nc).

    Args:
        act: (3, 8) actuator parameters; electric: 0 (mechanical energy) or 1 (electrical);
        dalpha, ddalpha: (3, Nc) crank rates [rad/s] and accelerations [rad/s^2] at the
        constraint points; tau, power: (3, Nc) crank torques [N m] and mechanical power [W]
        there; scales: (3,) per leg of each group (:mod:`.scaling`).
    """
    q = motor_quantities(act, tau, dalpha, ddalpha)
    p_energy = power + electric * (q["power"] - power)
    return p_energy, {g: per_leg(q[g], scales[g]) for g in MOTOR_GROUPS}
