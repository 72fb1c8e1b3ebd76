"""Inverse dynamics checked by physics: statics by hand, Newton-Euler, energy balances."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import reachable_angles

from capaman_nlp.model import actuator_torques, newton_euler_torques, platform_motion
from capaman_nlp.model.bspline import ClampedBSpline, evaluate
from capaman_nlp.model.dynamics import potential_energy
from capaman_nlp.model.sampling import energy

MODELS = ("simplified", "complete")


def test_statics_by_hand(machine):
    """At rest, z_P = mean(z_i) gives tau_i = (M g b / 3) cos(alpha_i) for the platform;
    the legs add b g cos(alpha_i) (m_b + m_c + m_h) (two cranks with centres at b/2).
    """
    m, g, b = machine.masses, machine.gravity, machine.geometry.b
    zero = np.zeros(3)
    for a in reachable_angles(machine, np.random.default_rng(3), 10):
        simple = actuator_torques(machine, a, zero, zero, "simplified")
        np.testing.assert_allclose(
            simple, m.platform * g * b / 3 * np.cos(a), rtol=1e-12, atol=1e-14
        )
        legs = actuator_torques(machine, a, zero, zero, "complete") - simple
        # the paper's eq. (8), gravity term: b g [m_b cos a + (m_c + m_h) sin 2a / (2 sin a)]
        eq8 = b * g * (m.crank * np.cos(a) + (m.coupler + m.bar) * np.sin(2 * a) / (2 * np.sin(a)))
        np.testing.assert_allclose(
            legs, b * g * np.cos(a) * (m.crank + m.coupler + m.bar), rtol=1e-12, atol=1e-14
        )
        np.testing.assert_allclose(legs, eq8, rtol=1e-12, atol=1e-14)


def test_newton_euler_equals_virtual_power(machine):
    rng = np.random.default_rng(4)
    for a in reachable_angles(machine, rng, 20):
        da, dda = rng.normal(size=3) * 3, rng.normal(size=3) * 50
        kane = actuator_torques(machine, a, da, dda, "simplified")
        ne = newton_euler_torques(machine, a, da, dda)
        assert np.abs(kane - ne).max() <= 1e-10 * max(1.0, np.abs(kane).max())


def test_batch_and_single_states_agree(proto):
    rng = np.random.default_rng(5)
    A = reachable_angles(proto, rng, 7).T
    dA, ddA = rng.normal(size=(3, 7)), rng.normal(size=(3, 7))
    for model in MODELS:
        batch = actuator_torques(proto, A, dA, ddA, model)
        assert batch.shape == (3, 7)
        for k in range(7):
            np.testing.assert_allclose(
                batch[:, k],
                actuator_torques(proto, A[:, k], dA[:, k], ddA[:, k], model),
                rtol=1e-14,
                atol=1e-15,
            )
    with pytest.raises(ValueError):
        actuator_torques(proto, A, dA[:, :3], ddA, "complete")


def random_rest_to_rest(problem, seed):
    """Control points (3, 8) of a random rest-to-rest path from start to end inside the box."""
    rng = np.random.default_rng(seed)
    n = problem.trajectory.control_points
    cp = problem.initial_control_points_rad.copy()
    lo, hi = problem.alpha_limits_rad.T
    for _ in range(100):
        trial = cp.copy()
        trial[:, 2:-2] += rng.normal(scale=0.03, size=(3, n - 4))
        trial = np.clip(trial, lo[:, None], hi[:, None])
        t = np.linspace(0, 1, 200)
        a = evaluate(ClampedBSpline(n), trial, 1.0, t)[0]
        from capaman_nlp.model.kinematics import pose_function

        reach = np.array(pose_function()(a, problem.model_parameters)[3])
        if reach.min() > 0.01:
            return trial
    return cp


@pytest.mark.parametrize("model", MODELS)
def test_power_balance_rest_to_rest(machine, model):
    """Work of the actuators = change of potential energy, for a rest-to-rest motion."""
    cp = random_rest_to_rest(machine, 7)
    dV = potential_energy(machine, machine.end_rad, model) - potential_energy(
        machine, machine.start_rad, model
    )
    for Tt in (0.2, 0.45):
        W = energy(machine, model, cp, Tt, mode="signed")
        assert W == pytest.approx(dV, rel=1e-8, abs=1e-12 * max(1.0, abs(dV)))
    # and the absolute work is at least |dV| (strictly more for a fast motion)
    assert energy(machine, model, cp, 0.2, mode="absolute") >= abs(dV) * (1 - 1e-9)


def kinetic_energy(problem, model, a, da):
    """T = 1/2 sum m v^2 + 1/2 w.Iw, written from the body list of docs/model.md by hand."""
    m, g = problem.masses, problem.geometry
    mo = platform_motion(problem, a, da, np.zeros(3))
    R = mo["R"]
    I = R @ np.diag(problem.platform_inertia) @ R.T
    T = 0.5 * (m.platform + m.payload) * mo["v"] @ mo["v"] + 0.5 * mo["omega"] @ I @ mo["omega"]
    if model == "complete":
        b = g.b
        # crank + follower about their pivots (m b^2 / 3), coupler (b alpha'), bar (b alpha' + s' n)
        T += np.sum(
            0.5 * 2 * m.crank * b * b / 3 * da**2
            + 0.5 * m.coupler * (b * da) ** 2
            + 0.5 * m.bar * ((b * da) ** 2 + mo["ds"] ** 2)
        )
    return T


@pytest.mark.parametrize("model", MODELS)
def test_instantaneous_power_equals_rate_of_total_energy(machine, model):
    """Tau . alpha' = d/dt (T + V) at any instant of any motion (not only rest-to-rest)."""
    rng = np.random.default_rng(8)
    h = 1e-5
    for a in reachable_angles(machine, rng, 5):
        da, dda = rng.normal(size=3), rng.normal(size=3) * 20

        def total(t):
            q, dq = a + da * t + 0.5 * dda * t * t, da + dda * t
            return kinetic_energy(machine, model, q, dq) + potential_energy(machine, q, model)

        rate = (total(h) - total(-h)) / (2 * h)
        power = actuator_torques(machine, a, da, dda, model) @ da
        assert power == pytest.approx(rate, rel=1e-6, abs=1e-8)
