"""Closed-form direct kinematics of the CaPaMan and the platform's motion.

Conventions (docs/model.md): legs at delta_i = 0, 2pi/3, 4pi/3; n_i = (cos d, sin d, 0) is
the leg's normal and slider axis, t_i = (-sin d, cos d, 0) lies along the frame link,
e3 is up. The top of bar i is

    H_i = r_b n_i + s_i n_i + y_i t_i + z_i e3,   y_i = b cos(alpha_i),  z_i = b sin(alpha_i) + h,

and the platform closes the loops, H_i = P + r_p R u_i. Given alpha (rad):

    z_P = mean(z_i),
    w = R^T e3 = ((z_1 - z_P)/r_p, (z_2 - z_3)/(sqrt(3) r_p), sqrt(1 - w1^2 - w2^2)),
    R = Rz(theta) Q(w),   Q = w3 I + [k]x + k k^T / (1 + w3),  k = w x e3,
    sin(theta) = 2 sum(y_i) / (3 r_p (1 + w3)),
    P_xy = (2/3) sum_i t_i (y_i - r_p t_i^T R u_i),   s_i = n_i . (P + r_p R u_i) - r_b.

Q is the minimal rotation taking w to e3, smooth for w3 > -1, so nothing here is
singular at the home pose (all alpha = 90 deg), unlike the paper's ZYZ Euler angles.
P_xy is the least-squares solution of the three equations t_i . P = ..., exact
because the three are consistent (sum_i t_i t_i^T = 3/2 I on the plane).

Every formula is written once, on CasADi symbols; the cached ``casadi.Function``
objects below evaluate it numerically (DM/numpy) or symbolically (SX/MX) alike.
The geometry and mass data enter as a parameter vector (:mod:`.machine`) so one graph
serves every machine and parametric sensitivities come for free.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from .machine import N_PARAM, PARAM_NAMES, parameters_of, unpack

__all__ = [
    "PARAM_NAMES",
    "N_PARAM",
    "DELTA",
    "N_AXES",
    "T_AXES",
    "U_AXES",
    "E3",
    "unpack",
    "leg_coordinates",
    "pose_expressions",
    "time_derivatives",
    "angular_velocity",
    "motion_expressions",
    "pose_function",
    "motion_function",
    "platform_pose",
    "platform_motion",
]
DELTA = np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0])
#: (3, 3) columns n_i, t_i, u_i (u_i is n_i expressed in the platform frame).
N_AXES = np.array([np.cos(DELTA), np.sin(DELTA), np.zeros(3)])
T_AXES = np.array([-np.sin(DELTA), np.cos(DELTA), np.zeros(3)])
U_AXES = N_AXES.copy()
E3 = np.array([0.0, 0.0, 1.0])


def _skew(v: Any) -> Any:
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0)
    )


def _vee(m: Any) -> Any:
    """Axial vector of the skew part of a 3x3 matrix."""
    return 0.5 * ca.vertcat(m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1])


def leg_coordinates(alpha: Any, p: Any) -> tuple[Any, Any]:
    """(y, z): in-plane coordinates [m] of H_i in leg frame i, each a 3-vector."""
    q = unpack(p)
    return q["b"] * ca.cos(alpha), q["b"] * ca.sin(alpha) + q["h"]


def pose_expressions(alpha: Any, p: Any) -> tuple[Any, Any, Any, Any]:
    """Direct kinematics on CasADi symbols.

    Args:
        alpha: (3,) crank angles [rad]; p: (13,) parameters (``PARAM_NAMES``).

    Returns:
        P (3,) [m], R (3, 3), s (3,) [m], and ``reach`` (2,): 1 - w1^2 - w2^2 and
        1 - sin(theta)^2, both > 0 exactly where the pose exists.
    """
    q = unpack(p)
    rp = q["r_p"]
    y, z = leg_coordinates(alpha, p)
    zp = (z[0] + z[1] + z[2]) / 3.0
    w1 = (z[0] - zp) / rp
    w2 = (z[1] - z[2]) / (np.sqrt(3.0) * rp)
    reach_tilt = 1.0 - w1**2 - w2**2
    w3 = ca.sqrt(reach_tilt)
    k = ca.vertcat(w2, -w1, 0)
    Q = w3 * ca.DM.eye(3) + _skew(k) + ca.mtimes(k, k.T) / (1.0 + w3)
    st = 2.0 * (y[0] + y[1] + y[2]) / (3.0 * rp * (1.0 + w3))
    reach_yaw = 1.0 - st**2
    ct = ca.sqrt(reach_yaw)
    Rz = ca.vertcat(ca.horzcat(ct, -st, 0), ca.horzcat(st, ct, 0), ca.horzcat(0, 0, 1))
    R = ca.mtimes(Rz, Q)
    RU = ca.mtimes(R, ca.DM(U_AXES))  # columns R u_i
    pxy: Any = 0
    for i in range(3):
        ti = ca.DM(T_AXES[:, i])
        pxy = pxy + ti * (y[i] - rp * ca.dot(ti, RU[:, i]))
    P = ca.vertcat(2.0 / 3.0 * pxy[0], 2.0 / 3.0 * pxy[1], zp)
    s = ca.vertcat(*[ca.dot(ca.DM(N_AXES[:, i]), P + rp * RU[:, i]) - q["r_b"] for i in range(3)])
    return P, R, s, ca.vertcat(reach_tilt, reach_yaw)


def time_derivatives(expr: Any, q: Any, dq: Any, ddq: Any) -> tuple[Any, Any]:
    """First and second time derivatives of ``expr(q(t))`` by forward AD.

    d/dt e = (de/dq) dq;  d2/dt2 e = d/dq[(de/dq) dq] dq + (de/dq) ddq.
    """
    d1 = ca.jtimes(expr, q, dq)
    d2 = ca.jtimes(d1, q, dq) + ca.jtimes(expr, q, ddq)
    return d1, d2


def angular_velocity(R: Any, q: Any, dq: Any) -> Any:
    """World-frame angular velocity omega from [omega]x = R' R^T (R a function of q)."""
    dR = ca.reshape(ca.jtimes(ca.vec(R), q, dq), 3, 3)
    return _vee(ca.mtimes(dR, R.T))


def motion_expressions(alpha: Any, dalpha: Any, ddalpha: Any, p: Any) -> dict[str, Any]:
    """Platform position, velocity, acceleration [m, m/s, m/s^2], R, angular velocity and
    acceleration [rad/s, rad/s^2] in the world frame, strokes and their rates.
    """
    P, R, s, reach = pose_expressions(alpha, p)
    v, a = time_derivatives(P, alpha, dalpha, ddalpha)
    ds, dds = time_derivatives(s, alpha, dalpha, ddalpha)
    omega = angular_velocity(R, alpha, dalpha)
    domega = ca.jtimes(omega, alpha, dalpha) + ca.jtimes(omega, dalpha, ddalpha)
    return {
        "P": P,
        "v": v,
        "a": a,
        "R": R,
        "omega": omega,
        "domega": domega,
        "s": s,
        "ds": ds,
        "dds": dds,
        "reach": reach,
    }


# ------------------------------------------------------------------ cached functions
@cache
def pose_function() -> ca.Function:
    """``pose(alpha[3], p[13]) -> (P[3], R[3x3], s[3], reach[2])`` as an SX Function."""
    alpha, p = ca.SX.sym("alpha", 3), ca.SX.sym("p", N_PARAM)
    P, R, s, reach = pose_expressions(alpha, p)
    return ca.Function(
        "pose", [alpha, p], [P, R, s, reach], ["alpha", "p"], ["P", "R", "s", "reach"]
    )


@cache
def motion_function() -> ca.Function:
    """``motion(alpha, dalpha, ddalpha, p) -> (P, v, a, R, omega, domega, s, ds, dds)``."""
    alpha, dalpha, ddalpha = (ca.SX.sym(n, 3) for n in ("alpha", "dalpha", "ddalpha"))
    p = ca.SX.sym("p", N_PARAM)
    m = motion_expressions(alpha, dalpha, ddalpha, p)
    names = ["P", "v", "a", "R", "omega", "domega", "s", "ds", "dds"]
    return ca.Function(
        "motion",
        [alpha, dalpha, ddalpha, p],
        [m[k] for k in names],
        ["alpha", "dalpha", "ddalpha", "p"],
        names,
    )


def _is_symbolic(x: Any) -> bool:
    return isinstance(x, (ca.SX, ca.MX))


def platform_pose(machine: Any, alpha: Any) -> tuple[Any, Any, Any]:
    """Platform pose for crank angles ``alpha`` [rad].

    Args:
        machine: a problem (anything with ``model_parameters``) or the (13,) vector.
        alpha: (3,) numbers, or a CasADi SX/MX 3-vector.

    Returns:
        ``(P, R, s)``: centre P (3,) [m], rotation R (3, 3) platform-to-world, slider
        strokes s (3,) [m]; numpy arrays for numeric input, CasADi expressions otherwise.
        A pose that does not exist returns NaN entries (``reach`` of :func:`pose_function`
        says where the pose exists).
    """
    p = parameters_of(machine)
    if _is_symbolic(alpha):
        P, R, s, _ = pose_function()(alpha, p)
        return P, R, s
    a = np.asarray(alpha, dtype=float).reshape(3)
    P, R, s, _ = pose_function()(a, p)
    return np.array(P).ravel(), np.array(R), np.array(s).ravel()


def platform_motion(machine: Any, alpha: Any, dalpha: Any, ddalpha: Any) -> dict[str, np.ndarray]:
    """Numeric platform motion at one state (each argument (3,), rad, rad/s, rad/s^2).

    Returns P, v, a [m, m/s, m/s^2], R (3, 3), omega, domega [rad/s, rad/s^2] (world
    frame), strokes s, ds, dds [m, m/s, m/s^2], keyed by those names.
    """
    out = motion_function()(
        *(np.asarray(x, dtype=float).reshape(3) for x in (alpha, dalpha, ddalpha)),
        parameters_of(machine),
    )
    names = motion_function().name_out()
    return {k: (np.array(v) if k == "R" else np.array(v).ravel()) for k, v in zip(names, out)}
