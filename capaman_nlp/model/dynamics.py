"""Exact inverse dynamics of the CaPaMan in its independent coordinates alpha.

Virtual power (Kane's equations): for bodies with mass m, centre-of-mass position
r(alpha), world inertia I and angular velocity omega = J_w(alpha) alpha',

    tau = sum_bodies  J_v^T m (r'' + g e3)  +  J_w^T (I omega' + omega x I omega),

with J_v = dr/dalpha, r'' = J_v alpha'' + (dJ_v/dt) alpha'  (forward AD, no hand
derivatives). Bodies (docs/model.md): the platform (mass M at P plus payload, inertia
R diag(Ixx, Iyy, Izz) R^T) for the ``simplified`` model; for ``complete`` also, per leg,
crank b_i and follower d_i (slender rods of mass m_b about n_i), the translating coupler
c_i (m_c) and the bar h_i (m_h, riding the slider: it moves with s_i n_i too).
tau_i [N m] acts on crank i, positive towards increasing alpha_i.

``newton_euler_platform`` is the paper's independent route for the platform: solve the
6 x 6 Newton-Euler system (eqs. 4-5) for the in-plane leg forces F_iy, F_iz, then
tau_Pi = b (F_iz cos alpha_i - F_iy sin alpha_i) (virtual work of the massless leg).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ProblemError
from .kinematics import (
    E3,
    N_AXES,
    T_AXES,
    U_AXES,
    angular_velocity,
    platform_pose,
    pose_expressions,
    time_derivatives,
)
from .machine import N_PARAM, parameters_of, unpack

MODELS = ("simplified", "complete")


def check_model(model: str) -> None:
    """Raise :class:`~capaman_nlp.exceptions.ProblemError` unless ``model`` is a known model."""
    if model not in MODELS:
        raise ProblemError("model", model, f"must be one of {MODELS}")


def _translation(r: Any, m: Any, g: Any, q: Any, dq: Any, ddq: Any) -> Any:
    """Generalised inertia-plus-gravity force J_v^T m (r'' + g e3) of a point mass [N m]."""
    _, acc = time_derivatives(r, q, dq, ddq)
    return ca.mtimes(ca.jacobian(r, q).T, m * (acc + g * ca.DM(E3)))


def _rotation(omega: Any, inertia: Any, q: Any, dq: Any, ddq: Any) -> Any:
    """Generalised force J_w^T (I w' + w x I w) of a rotating body [N m]."""
    domega = ca.jtimes(omega, q, dq) + ca.jtimes(omega, dq, ddq)
    iw = ca.mtimes(inertia, omega)
    return ca.mtimes(ca.jacobian(omega, dq).T, ca.mtimes(inertia, domega) + ca.cross(omega, iw))


def torque_expressions(alpha: Any, dalpha: Any, ddalpha: Any, p: Any, model: str) -> Any:
    """(3,) actuator torques [N m] for one state, on CasADi symbols (see module doc)."""
    check_model(model)
    c = unpack(p)
    g = c["g"]
    P, R, s, _ = pose_expressions(alpha, p)
    # Mobile platform.
    tau = _translation(P, c["M"], g, alpha, dalpha, ddalpha)
    i_body = ca.diag(ca.vertcat(c["Ixx"], c["Iyy"], c["Izz"]))
    tau += _rotation(
        angular_velocity(R, alpha, dalpha), ca.mtimes([R, i_body, R.T]), alpha, dalpha, ddalpha
    )
    if model == "simplified":
        return tau
    b, a, h = c["b"], c["a"], c["h"]
    for i in range(3):
        n, t = ca.DM(N_AXES[:, i]), ca.DM(T_AXES[:, i])
        e = ca.cos(alpha[i]) * t + ca.sin(alpha[i]) * ca.DM(E3)  # crank direction
        o = c["r_b"] * n  # O_i
        rod = c["m_b"] * b**2 / 12.0 * (ca.DM.eye(3) - ca.mtimes(e, e.T))
        omega = dalpha[i] * n  # crank and follower
        for pivot in (o - a / 2.0 * t, o + a / 2.0 * t):  # A_i (crank), D_i (follower)
            tau += _translation(pivot + b / 2.0 * e, c["m_b"], g, alpha, dalpha, ddalpha)
            tau += _rotation(omega, rod, alpha, dalpha, ddalpha)
        tau += _translation(o + b * e, c["m_c"], g, alpha, dalpha, ddalpha)  # coupler
        bar = o + s[i] * n + b * e + h / 2.0 * ca.DM(E3)  # bar centre
        tau += _translation(bar, c["m_h"], g, alpha, dalpha, ddalpha)
    return tau


def newton_euler_expressions(alpha: Any, dalpha: Any, ddalpha: Any, p: Any) -> tuple[Any, Any]:
    """Platform-only torques by the paper's Newton-Euler route.

    Returns:
        tau_P (3,) [N m] and F (6,) = (F_1y, F_1z, F_2y, F_2z, F_3y, F_3z) [N], the force
        each leg applies to the platform at H_i in (t_i, e3) components.
    """
    c = unpack(p)
    P, R, _, _ = pose_expressions(alpha, p)
    _, acc = time_derivatives(P, alpha, dalpha, ddalpha)
    omega = angular_velocity(R, alpha, dalpha)
    domega = ca.jtimes(omega, alpha, dalpha) + ca.jtimes(omega, dalpha, ddalpha)
    inertia = ca.mtimes([R, ca.diag(ca.vertcat(c["Ixx"], c["Iyy"], c["Izz"])), R.T])
    cols = []
    for i in range(3):
        r = c["r_p"] * ca.mtimes(R, ca.DM(U_AXES[:, i]))
        for d in (ca.DM(T_AXES[:, i]), ca.DM(E3)):
            cols.append(ca.vertcat(d, ca.cross(r, d)))
    A = ca.horzcat(*cols)
    rhs = ca.vertcat(
        c["M"] * (acc + c["g"] * ca.DM(E3)),
        ca.mtimes(inertia, domega) + ca.cross(omega, ca.mtimes(inertia, omega)),
    )
    F = ca.solve(A, rhs)
    tau = ca.vertcat(
        *[
            c["b"] * (F[2 * i + 1] * ca.cos(alpha[i]) - F[2 * i] * ca.sin(alpha[i]))
            for i in range(3)
        ]
    )
    return tau, F


@cache
def torque_function(model: str) -> ca.Function:
    """``tau(alpha[3], dalpha[3], ddalpha[3], p[13]) -> tau[3]`` as an SX Function [N m]."""
    check_model(model)
    x = [ca.SX.sym(n, 3) for n in ("alpha", "dalpha", "ddalpha")]
    p = ca.SX.sym("p", N_PARAM)
    return ca.Function(
        f"tau_{model}",
        [*x, p],
        [torque_expressions(x[0], x[1], x[2], p, model)],
        ["alpha", "dalpha", "ddalpha", "p"],
        ["tau"],
    )


@cache
def newton_euler_function() -> ca.Function:
    """``ne(alpha, dalpha, ddalpha, p) -> (tau_P[3], F[6])``, the paper's route (a symbolic
    6 x 6 linear solve on SX).
    """
    x = [ca.SX.sym(n, 3) for n in ("alpha", "dalpha", "ddalpha")]
    p = ca.SX.sym("p", N_PARAM)
    tau, F = newton_euler_expressions(x[0], x[1], x[2], p)
    return ca.Function(
        "newton_euler", [*x, p], [tau, F], ["alpha", "dalpha", "ddalpha", "p"], ["tau", "F"]
    )


def _call(fun: ca.Function, machine: Any, states: tuple[Any, Any, Any]) -> Any:
    """Evaluate a state function for one state (3,) or N states (3, N), or symbolically."""
    p = parameters_of(machine)
    if any(isinstance(x, (ca.SX, ca.MX)) for x in states):
        return fun(*states, p)
    arrs = [np.asarray(x, dtype=float) for x in states]
    shape = arrs[0].shape
    if any(a.shape != shape for a in arrs) or shape[0] != 3 or len(shape) > 2:
        raise ValueError(
            f"alpha, dalpha, ddalpha must share a shape (3,) or (3, N), got "
            f"{[a.shape for a in arrs]}"
        )
    cols = [a.reshape(3, -1) for a in arrs]
    out = fun(*cols, p)
    out = out[0] if isinstance(out, (tuple, list)) else out
    return np.array(out).reshape(shape)


def actuator_torques(
    machine: Any, alpha: Any, dalpha: Any, ddalpha: Any, model: str = "complete"
) -> Any:
    """Actuator torques tau [N m] of inverse dynamics.

    Args:
        machine: a problem (anything with ``model_parameters``) or the (13,) vector.
        alpha, dalpha, ddalpha: crank angles [rad], rates [rad/s], accelerations
            [rad/s^2]; each (3,) for one state or (3, N) for N states, or CasADi SX/MX.
        model: ``"simplified"`` (platform only) or ``"complete"`` (every body).

    Returns:
        (3,) or (3, N) numpy array, or a CasADi expression for symbolic input.
    """
    return _call(torque_function(model), machine, (alpha, dalpha, ddalpha))


def newton_euler_torques(machine: Any, alpha: Any, dalpha: Any, ddalpha: Any) -> Any:
    """Platform-only torques [N m] by Newton-Euler (independent of ``actuator_torques``)."""
    return _call(newton_euler_function(), machine, (alpha, dalpha, ddalpha))


def potential_energy(machine: Any, alpha: np.ndarray, model: str = "complete") -> float:
    """Gravitational potential energy [J] at crank angles ``alpha`` (3,) [rad].

    Reference z = 0 at the base plane; used to check the power balance.
    """
    check_model(model)
    c = {k: float(v) for k, v in unpack(parameters_of(machine)).items()}
    a = np.asarray(alpha, dtype=float)
    P, _, _ = platform_pose(machine, a)
    V = c["M"] * c["g"] * P[2]
    if model == "complete":
        sa, h, b = np.sin(a), c["h"], c["b"]
        # cranks + followers at b/2 sin(a), coupler at b sin(a), bar at b sin(a) + h/2
        V += c["g"] * np.sum(
            2 * c["m_b"] * b / 2 * sa + c["m_c"] * b * sa + c["m_h"] * (b * sa + h / 2)
        )
    return float(V)
