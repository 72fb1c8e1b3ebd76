"""Geared DC motors at the cranks: the crank torque of inverse dynamics becomes motor
torque, current, voltage and electrical power.

Per leg i (SI; joint side = crank side of the gearbox, motor side = rotor):

    tau_j = tau + J_r N^2 alpha'' + b_v alpha' + tau_c sgn(alpha')     joint torque [N m]
    tau_m = tau_j / N        I = tau_m / k_t        U = k_t N alpha' + R I
    P     = U I = tau alpha' + J_r N^2 alpha'' alpha' + b_v alpha'^2 + tau_c sgn(alpha') alpha'
                  + R I^2

with tau the crank torque of :mod:`.dynamics` [N m], N the gear ratio (motor turns per
crank turn), J_r the rotor inertia [kg m^2] (reflected as J_r N^2), b_v [N m s/rad] and
tau_c [N m] viscous and Coulomb friction at the joint, k_t the torque constant [N m/A]
(= the back-EMF constant [V s/rad] in SI) and R the winding resistance [Ohm]. The five
terms of P are the mechanical power, the rotor's kinetic-energy rate, the viscous and
Coulomb losses and the copper loss; the gearbox is lossless apart from its friction.

The supply delivers P where P > 0; where P < 0 the drive brakes, and a fraction eta
(``regeneration``) of that power returns to the supply (eta = 0: all of it burns in a
brake resistor). Per drive, the supply power is

    P_s = max(P, 0) + eta min(P, 0).

Coulomb friction is non-smooth at alpha' = 0. The NLP uses sgn_eps(v) = v / sqrt(v^2 +
eps^2) (eps = ``coulomb_smoothing`` [rad/s]); the fine-grid verification uses the exact
sign, so every reported electrical number and every motor limit is checked against the
non-smooth model. Per unit time the smoothed Coulomb loss tau_c v sgn_eps(v) is below the
exact tau_c |v| by at most 0.30 tau_c eps (the maximum of x - x^2 / sqrt(1 + x^2) over
x >= 0 is 0.300); the copper loss differs only where |v| is a few eps. At rest (v = 0)
both give no friction torque: what static friction then holds is not a motor load.

One source of truth: :func:`motor_quantities` is written with arithmetic operators only,
so the same lines build CasADi expressions (SX/MX, the NLP) and evaluate numpy arrays
(the verification, the outputs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

#: Columns of the (3, 8) actuator parameter matrix (one row per leg, SI units).
ACTUATOR_NAMES = (
    "gear_ratio",
    "rotor_inertia",
    "viscous",
    "coulomb",
    "torque_constant",
    "resistance",
    "regeneration",
    "coulomb_smoothing",
)
N_ACTUATOR = len(ACTUATOR_NAMES)
#: Parts of the electrical power, in the order of the formula for P (module doc).
POWER_PARTS = ("mechanical", "rotor", "viscous", "coulomb", "copper")
REST_SPEED = 1e-9  # rad/s: below it a crank is at rest for the exact Coulomb sign


def actuator_parameters_of(machine: Any) -> np.ndarray | None:
    """(3, 8) actuator parameters of ``machine`` (a problem's ``actuator_parameters``, or
    the matrix itself), or None when the machine has no actuator model.
    """
    act = getattr(
        machine,
        "actuator_parameters",
        machine if isinstance(machine, np.ndarray) and machine.ndim == 2 else None,
    )
    if act is None:
        return None
    arr = np.asarray(act, dtype=float)
    if arr.shape != (3, N_ACTUATOR):
        raise ValueError(
            f"actuator parameters must be (3, {N_ACTUATOR}) {ACTUATOR_NAMES}, got {arr.shape}"
        )
    return arr


def _column(act: Any, k: int, like: Any) -> Any:
    """Column k of the actuator matrix, shaped to multiply ``like`` (3, N) elementwise."""
    if isinstance(like, (ca.SX, ca.MX, ca.DM)):
        return ca.repmat(act[:, k], 1, like.shape[1])
    return np.asarray(act)[:, k : k + 1]


def friction_sign(v: Any, eps: Any, exact: bool = False) -> Any:
    """sgn_eps(v) = v / sqrt(v^2 + eps^2) [-], or with ``exact`` (numpy only) the sign of v,
    0 where |v| <= REST_SPEED (round-off of a rate that is zero must not switch friction on).
    """
    if exact:
        return np.sign(v) * (np.abs(v) > REST_SPEED)
    return v / (v * v + eps * eps) ** 0.5


def motor_quantities(
    act: Any, tau: Any, dalpha: Any, ddalpha: Any, exact: bool = False
) -> dict[str, Any]:
    """Motor torque, current, voltage and electrical power of every leg at every sample.

    Args:
        act: (3, 8) actuator parameters (columns :data:`ACTUATOR_NAMES`), numeric or symbolic.
        tau: (3, N) crank torques of inverse dynamics [N m].
        dalpha, ddalpha: (3, N) crank rates [rad/s] and accelerations [rad/s^2].
        exact: the exact Coulomb sign (numpy input only) instead of the smoothed one.

    Returns:
        dict of (3, N) arrays/expressions: ``joint_torque`` tau_j [N m], ``motor_torque``
        tau_m [N m], ``current`` I [A], ``voltage`` U [V], ``power`` P = U I [W], and the
        parts of P (:data:`POWER_PARTS`) [W], which sum to P.
    """
    N, Jr, bv, tc, kt, R, _, eps = (_column(act, k, tau) for k in range(N_ACTUATOR))
    rotor = Jr * N * N * ddalpha
    coulomb = tc * friction_sign(dalpha, eps, exact)
    joint = tau + rotor + bv * dalpha + coulomb
    current = joint / (N * kt)
    voltage = kt * N * dalpha + R * current
    return {
        "joint_torque": joint,
        "motor_torque": joint / N,
        "current": current,
        "voltage": voltage,
        "power": voltage * current,
        "mechanical": tau * dalpha,
        "rotor": rotor * dalpha,
        "viscous": bv * dalpha * dalpha,
        "coulomb": coulomb * dalpha,
        "copper": R * current * current,
    }


def supply_power(act: Any, power: Any) -> Any:
    """P_s = max(P, 0) + eta min(P, 0) [W], (3, N) numpy: the power drawn from the supply."""
    eta = np.asarray(act)[:, 6:7]
    return np.maximum(power, 0.0) + eta * np.minimum(power, 0.0)


@dataclass(frozen=True)
class EnergySplit:
    """Where the electrical energy of a plan goes, summed over the legs [J].

    ``supply`` = drawn - regenerated, the energy the supply delivers net;
    ``drawn`` = integral of max(P, 0); ``braking`` = integral of -min(P, 0), of which
    ``regenerated`` returns to the supply and ``dissipated_braking`` burns;
    ``mechanical`` = the work of the crank torques (= the potential-energy change of a
    rest-to-rest move), ``mechanical_absolute`` = the integral of |tau alpha'| (the
    default objective's E), ``rotor`` = the change of the rotors' kinetic energy (0 rest to
    rest), ``viscous``, ``coulomb``, ``copper`` the losses. Balance:
    drawn - braking = mechanical + rotor + viscous + coulomb + copper.
    """

    supply: float
    drawn: float
    braking: float
    regenerated: float
    dissipated_braking: float
    mechanical: float
    rotor: float
    viscous: float
    coulomb: float
    copper: float
    mechanical_absolute: float

    def to_dict(self) -> dict[str, float]:
        """Plain data (``solution.json``'s ``energy_split``)."""
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def energy_split(act: np.ndarray, quantities: dict[str, np.ndarray], t: np.ndarray) -> EnergySplit:
    """:class:`EnergySplit` of sampled :func:`motor_quantities` on times ``t`` (N,) [s]
    (trapezoidal rule: use a fine grid).
    """

    def integral(x: np.ndarray) -> float:
        return float(np.trapezoid(np.asarray(x).sum(axis=0), t))

    P = quantities["power"]
    eta = np.asarray(act)[:, 6:7]
    braking = np.maximum(-P, 0.0)
    parts = {k: integral(quantities[k]) for k in POWER_PARTS}
    drawn, brk, regen = integral(np.maximum(P, 0.0)), integral(braking), integral(eta * braking)
    return EnergySplit(
        supply=drawn - regen,
        drawn=drawn,
        braking=brk,
        regenerated=regen,
        dissipated_braking=brk - regen,
        **parts,
        mechanical_absolute=integral(np.abs(quantities["mechanical"])),
    )
