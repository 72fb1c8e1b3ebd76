"""Closed-form direct kinematics: closure, an independent root-finding solve, Jacobians."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from helpers import random_machine, reachable_angles
from scipy.optimize import fsolve
from scipy.spatial.transform import Rotation

from capaman_nlp.model import platform_motion, platform_pose
from capaman_nlp.model.kinematics import E3, N_AXES, T_AXES, U_AXES


def leg_tops(problem, alpha, s):
    g = problem.geometry
    return np.array(
        [
            (g.r_b + s[i]) * N_AXES[:, i]
            + g.b * np.cos(alpha[i]) * T_AXES[:, i]
            + (g.b * np.sin(alpha[i]) + g.h) * E3
            for i in range(3)
        ]
    )


def platform_tops(problem, P, R):
    return np.array([P + problem.geometry.r_p * R @ U_AXES[:, i] for i in range(3)])


def test_closure_residual(machine):
    for a in reachable_angles(machine, np.random.default_rng(0), 50):
        P, R, s = platform_pose(machine, a)
        assert np.abs(leg_tops(machine, a, s) - platform_tops(machine, P, R)).max() <= 1e-12
        assert np.abs(R.T @ R - np.eye(3)).max() <= 1e-13 and np.linalg.det(R) == pytest.approx(1.0)
        # the platform frame's X axis points from P to H_1
        h1 = platform_tops(machine, P, R)[0] - P
        assert h1 / np.linalg.norm(h1) == pytest.approx(R[:, 0], abs=1e-12)


def test_against_root_finding_of_the_closure_equations(machine):
    """Solve H_leg(alpha, s) = P + r_p R(rotvec) u_i for (P, rotvec, s) with fsolve,
    continued from the home pose (alpha = 90 deg) in small steps: no closed form used.
    """
    g = machine.geometry
    home = np.radians([90.0, 90.0, 90.0])
    # at home the platform is level and centred: P = (0, 0, b + h), R = I, s = r_p - r_b
    z_home = np.concatenate([[0, 0, g.b + g.h], np.zeros(3), np.full(3, g.r_p - g.r_b)])
    for a in reachable_angles(machine, np.random.default_rng(1), 8):
        z = z_home
        for lam in np.linspace(0.0, 1.0, 11)[1:]:
            q = home + lam * (a - home)

            def residual(z):
                P, R, s = z[:3], Rotation.from_rotvec(z[3:6]).as_matrix(), z[6:]
                return (leg_tops(machine, q, s) - platform_tops(machine, P, R)).ravel()

            z, info, ok, msg = fsolve(residual, z, full_output=True, xtol=1e-13)
            assert ok in (1, 3) and np.abs(residual(z)).max() < 1e-13, msg
        P, R, s = platform_pose(machine, a)
        np.testing.assert_allclose(z[:3], P, atol=1e-10)
        np.testing.assert_allclose(Rotation.from_rotvec(z[3:6]).as_matrix(), R, atol=1e-10)
        np.testing.assert_allclose(z[6:], s, atol=1e-10)


def test_home_pose(proto):
    for machine in (proto, random_machine(4)):
        P, R, s = platform_pose(machine, np.radians([90, 90, 90]))
        g = machine.geometry
        np.testing.assert_allclose(P, [0, 0, g.b + g.h], atol=1e-15)
        np.testing.assert_allclose(R, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(s, g.r_p - g.r_b, atol=1e-15)


def test_equal_cranks_turn_the_platform_about_z(proto):
    """All alpha equal: a horizontal platform turned by sin(theta) = b cos(alpha) / r_p."""
    a = np.radians(75.0)
    P, R, _ = platform_pose(proto, np.full(3, a))
    th = np.arcsin(proto.geometry.b * np.cos(a) / proto.geometry.r_p)
    np.testing.assert_allclose(R, Rotation.from_euler("z", th).as_matrix(), atol=1e-14)


def test_jacobians_and_rates_against_finite_differences(machine):
    rng = np.random.default_rng(2)
    h = 1e-6
    for a in reachable_angles(machine, rng, 5):
        da, dda = rng.normal(size=3), rng.normal(size=3) * 10

        def at(t):
            q = a + da * t + 0.5 * dda * t * t
            return platform_pose(machine, q)

        m = platform_motion(machine, a, da, dda)
        (Pm, Rm, sm), (P0, R0, s0), (Pp, Rp, sp) = at(-h), at(0.0), at(h)
        np.testing.assert_allclose(m["v"], (Pp - Pm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(m["a"], (Pp - 2 * P0 + Pm) / h**2, atol=2e-3)
        np.testing.assert_allclose(m["ds"], (sp - sm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(m["dds"], (sp - 2 * s0 + sm) / h**2, atol=2e-3)
        W = (Rp - Rm) / (2 * h) @ R0.T
        np.testing.assert_allclose(m["omega"], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-7)
        # angular acceleration: FD of omega along the same path
        om = [
            platform_motion(machine, a + da * t + 0.5 * dda * t * t, da + dda * t, dda)["omega"]
            for t in (-h, h)
        ]
        np.testing.assert_allclose(m["domega"], (om[1] - om[0]) / (2 * h), atol=1e-6)


def test_symbolic_and_numeric_agree(proto):
    a = np.radians([72.0, 101.0, 88.0])
    for sym in (ca.SX, ca.MX):
        x = sym.sym("a", 3)
        P, R, s = platform_pose(proto, x)
        f = ca.Function("f", [x], [P, R, s])
        Pn, Rn, sn = platform_pose(proto, a)
        out = f(a)
        np.testing.assert_allclose(np.array(out[0]).ravel(), Pn, atol=1e-15)
        np.testing.assert_allclose(np.array(out[1]), Rn, atol=1e-15)
        np.testing.assert_allclose(np.array(out[2]).ravel(), sn, atol=1e-15)
