"""Motor outputs: the exact Coulomb friction in sampled quantities (not the NLP's
smoothing), and df*/d(limit) of binding current, voltage and motor-torque limits
against re-solves (its sign, and its value against a finite difference).
"""

from __future__ import annotations

import numpy as np
import pytest

from capaman_nlp.model.actuators import REST_SPEED, energy_split, motor_quantities
from capaman_nlp.model.bspline import ClampedBSpline
from capaman_nlp.model.sampling import sample
from capaman_nlp.planning.planner import Planner
from capaman_nlp.planning.verify import verify
from capaman_nlp.problem import load_problem
from capaman_nlp.studies.sensitivities import SensitivityModel


@pytest.fixture(scope="module")
def motors():
    return load_problem("capaman_prototype_motors")


# ---------------------------------------------------- exact Coulomb at a small rate
#: crank rates [rad/s] of the three legs: well below the smoothing eps (0.01 rad/s) but
#: moving, 10x above the rest threshold (1e-9 rad/s) in the other direction, and below it
RATES = np.array([1e-3, -1e-8, 1e-11])
TT = 2.0


def constant_rate(problem, rates: np.ndarray, Tt: float) -> np.ndarray:
    """(3, n) control points of alpha_i(t) = start_i + rate_i t, exactly: a clamped
    B-spline reproduces a straight line when its control points sit on it at the
    Greville abscissae (the means of d consecutive inner knots).
    """
    n, d = problem.trajectory.control_points, problem.trajectory.degree
    knots = ClampedBSpline(n, d).knots
    greville = np.array([knots[k + 1 : k + d + 1].mean() for k in range(n)])
    return problem.start_rad[:, None] + (rates * Tt)[:, None] * greville[None, :]


@pytest.fixture(scope="module")
def slow_move(motors):
    t = np.linspace(0.0, TT, 201)
    return t, sample(motors, "complete", constant_rate(motors, RATES, TT), TT, t)


def test_the_slow_move_has_the_constant_rates(slow_move):
    _, S = slow_move
    for leg in (0, 1):
        assert S.dalpha[leg] == pytest.approx(np.full(S.t.size, RATES[leg]), rel=1e-6)
    assert 0.0 < S.dalpha[2].min() and S.dalpha[2].max() < 2e-11  # round-off of 1e-11 rad/s
    assert np.abs(S.ddalpha).max() < 1e-12 and abs(RATES[1]) >= 10 * REST_SPEED > 100 * abs(
        RATES[2]
    )


def test_sampled_current_and_motor_torque_carry_the_full_coulomb_term(motors, slow_move):
    """tau_j = tau + J_r N^2 alpha'' + b_v alpha' + tau_c sgn(alpha'), by hand from the
    sampled crank torques: sgn is the exact sign (+1, -1), 0 below 1e-9 rad/s.
    """
    _, S = slow_move
    N, Jr, bv, tc, kt, R, _, eps = (motors.actuator_parameters[:, k : k + 1] for k in range(8))
    sign = np.array([[1.0], [-1.0], [0.0]])
    joint = S.tau + Jr * N**2 * S.ddalpha + bv * S.dalpha + tc * sign
    current = joint / (N * kt)
    assert S.motor["joint_torque"] == pytest.approx(joint, rel=1e-12, abs=1e-15)
    assert S.motor["motor_torque"] == pytest.approx(joint / N, rel=1e-12, abs=1e-15)
    assert S.motor["current"] == pytest.approx(current, rel=1e-12, abs=1e-15)
    assert S.motor["voltage"] == pytest.approx(
        kt * N * S.dalpha + R * current, rel=1e-12, abs=1e-15
    )
    # the smoothed sign would have given a tenth of the friction on leg 1 and none on leg 2
    smooth = motor_quantities(motors.actuator_parameters, S.tau, S.dalpha, S.ddalpha)
    gap = (S.motor["current"] - smooth["current"]) * sign
    assert gap[:2].min() > 0.85 * float(tc[0, 0] / (N[0, 0] * kt[0, 0])) > 0.02  # A
    assert np.abs(gap[2]).max() < 1e-12


def test_the_verification_and_the_energy_split_use_the_exact_sign(motors, slow_move):
    """The fine grid's motor peaks and the Coulomb loss: tau_c |alpha'| integrated is
    tau_c times the distance moved (rest below 1e-9 rad/s counts nothing).
    """
    t, S = slow_move
    cp = constant_rate(motors, RATES, TT)
    v = verify(motors, "complete", cp, TT, 0.0)
    assert v.motor_peaks["current_A"] == pytest.approx(
        float(np.abs(S.motor["current"]).max()), rel=1e-9
    )
    assert v.motor_peaks["motor_torque_Nm"] == pytest.approx(
        float(np.abs(S.motor["motor_torque"]).max()), rel=1e-9
    )
    tc = motors.actuator_parameters[:, 3]
    split = energy_split(S.actuators, S.motor, t)
    assert split.coulomb == pytest.approx(
        float(tc[0] * abs(RATES[0]) * TT + tc[1] * abs(RATES[1]) * TT), rel=1e-6
    )


# -------------------------------------------------------------- df*/d(limit) of motors
@pytest.fixture(scope="module")
def planner(motors):
    return Planner(motors, "complete")


@pytest.fixture(scope="module")
def lowering(motors):
    """The move backwards: the back-EMF makes the voltage negative, so its limit binds on
    the negative side (a multiplier < 0 on a magnitude limit).
    """
    t = motors.trajectory
    return motors.replace(
        {"trajectory.start_deg": list(t.end_deg), "trajectory.end_deg": list(t.start_deg)}
    )


CASES = [
    ("current", "lifting", "hi"),
    ("motor_torque", "lifting", "hi"),
    ("voltage", "lowering", "lo"),
]
H_REL = 1e-4  # step of the finite difference, relative to the limit


def _binding(planner, problem, kind):
    """(problem with every leg's limit 0.85 of its free peak, limits (3,))."""
    free = planner.solve(problem)
    assert free.ok
    lim = 0.85 * np.abs(free.sample().motor[kind]).max(axis=1)
    return problem.replace({f"actuators.limits.{kind}": lim.tolist()}), lim, free


@pytest.mark.parametrize("kind, move, side", CASES)
def test_df_dlimit_of_a_binding_motor_limit_matches_re_solves(
    planner, motors, lowering, kind, move, side
):
    """The reported df*/d(limit) of a leg (its entries summed over the points where it
    binds) against central differences of re-solves, h = 1e-4 of the limit, each from the
    solution. ``refine=0``: no node bounds are tightened, so f* is the NLP's own value
    function, whose slope the envelope theorem gives exactly while the active set holds;
    the difference's truncation error is O(h^2) and IPOPT's tol (1e-8) shifts f* by
    ~1e-9, against f* changes of ~1e-5 over 2h: agreement within 1e-3 (measured 4e-6).
    (With tightening the comparison holds only to ~12 %: the offsets, 1.5 x each leg's
    between-node excess, move with the limit, and across legs: relaxing leg 3's current
    limit by dL raises leg 2's excess by 0.008 dL, whose tighter bound costs leg 2's
    multiplier, -3.8 x 1.5 x 0.008 = +0.045 of the -0.417 reported.)
    """
    base = motors if move == "lifting" else lowering
    tight, lim, _ = _binding(planner, base, kind)
    sol = planner.solve(tight, refine=0)
    key = f"actuators.limits.{kind}"
    active = [c for c in sol.active_constraints if c.name.startswith(key + ".")]
    assert active and {c.side for c in active} == {side}
    assert all(c.df_dlimit < 0 for c in active)  # a tighter limit never lowers f*
    slope = {i: sum(c.df_dlimit for c in active if c.name == f"{key}.{i}") for i in range(3)}
    leg = max(slope, key=lambda i: abs(slope[i]))
    h = H_REL * lim[leg]
    f = {}
    for s in (1.0, -1.0):
        moved = lim.copy()
        moved[leg] += s * h
        r = planner.solve(tight.replace({key: moved.tolist()}), guess=sol.plan, refine=0)
        assert r.solver.success
        f[s] = r.optimal.f
    assert f[-1.0] > sol.optimal.f > f[1.0]  # tighter costs more, looser less
    assert slope[leg] == pytest.approx((f[1.0] - f[-1.0]) / (2 * h), rel=1e-3)
    # the sensitivity study's envelope-theorem number is the same slope
    (sens,) = SensitivityModel(planner).of(sol, [f"{key}.{leg}"], metrics=False)
    # (it counts every multiplier above ACTIVE_TOL, at the bound or not: 1e-6 apart here)
    assert sens.df_dp == pytest.approx(slope[leg], rel=1e-4)


@pytest.mark.parametrize("kind, move, side", CASES)
def test_tightening_a_binding_motor_limit_never_lowers_the_optimum(
    planner, motors, lowering, kind, move, side
):
    """The default solve (node bounds tightened where the grid found an excess): the
    plan holds the limit, the limit binds, df*/d(limit) < 0, and a limit 0.1 % tighter
    gives an f* that is not lower.
    """
    base = motors if move == "lifting" else lowering
    tight, lim, free = _binding(planner, base, kind)
    sol = planner.solve(tight)
    assert sol.ok, (sol.status, sol.verification.violated)
    key = f"actuators.limits.{kind}"
    active = [c for c in sol.active_constraints if c.name.startswith(key + ".")]
    assert active and {c.side for c in active} == {side} and all(c.df_dlimit < 0 for c in active)
    peak = np.abs(sol.sample().motor[kind]).max(axis=1)
    assert np.all(peak <= lim * (1 + 1e-6)) and sol.optimal.f > free.optimal.f
    tighter = planner.solve(tight.replace({key: (lim * (1 - 1e-3)).tolist()}), guess=sol.plan)
    assert tighter.ok and tighter.optimal.f >= sol.optimal.f - 1e-12
