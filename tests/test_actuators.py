"""Geared DC motors: hand calculations, the energy balance, the Coulomb smoothing bound,
motor limits that bind and hold, and bad actuator values.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from capaman_nlp.cli import main
from capaman_nlp.exceptions import ProblemError
from capaman_nlp.model.actuators import energy_split, friction_sign, motor_quantities, supply_power
from capaman_nlp.model.dynamics import actuator_torques, potential_energy
from capaman_nlp.model.sampling import energy, sample
from capaman_nlp.planning.planner import Planner
from capaman_nlp.problem import load_problem

MOTOR = {
    "gear_ratio": 66,
    "torque_constant": 0.0234,
    "resistance": 2.18,
    "rotor_inertia": 1.05e-6,
    "viscous": 0.004,
    "coulomb": 0.05,
}


@pytest.fixture(scope="module")
def motors():
    return load_problem("capaman_prototype_motors")


def _act(**kw):
    """(3, 8) parameters: N, J_r, b_v, tau_c, k_t, R, eta, eps."""
    d = {
        "N": 50.0,
        "Jr": 2e-6,
        "bv": 0.01,
        "tc": 0.03,
        "kt": 0.02,
        "R": 1.5,
        "eta": 0.0,
        "eps": 0.01,
        **kw,
    }
    return np.tile([d[k] for k in ("N", "Jr", "bv", "tc", "kt", "R", "eta", "eps")], (3, 1))


def test_constant_velocity_segment_by_hand():
    act = _act()
    tau, v = np.full((3, 1), 0.4), np.full((3, 1), 2.0)
    q = motor_quantities(act, tau, v, np.zeros((3, 1)), exact=True)
    joint = 0.4 + 0.01 * 2.0 + 0.03  # no acceleration: no rotor torque
    current = joint / (50 * 0.02)
    voltage = 0.02 * 50 * 2.0 + 1.5 * current
    assert q["joint_torque"][0, 0] == pytest.approx(joint, rel=1e-14)
    assert q["motor_torque"][0, 0] == pytest.approx(joint / 50, rel=1e-14)
    assert q["current"][0, 0] == pytest.approx(current, rel=1e-14)
    assert q["power"][0, 0] == pytest.approx(voltage * current, rel=1e-14)
    # P = mechanical + friction + copper: the same number two ways
    assert q["power"][0, 0] == pytest.approx(
        0.4 * 2 + 0.01 * 4 + 0.03 * 2 + 1.5 * current**2, rel=1e-14
    )


def test_accelerating_the_rotor_by_hand():
    """No load, at rest, alpha'' = 10 rad/s^2: the joint torque is the reflected J_r N^2 alpha''."""
    act = _act(tc=0.0)
    q = motor_quantities(act, np.zeros((3, 1)), np.zeros((3, 1)), np.full((3, 1), 10.0), exact=True)
    assert q["joint_torque"][0, 0] == pytest.approx(2e-6 * 50**2 * 10.0, rel=1e-14)  # 0.05 N m
    assert q["current"][0, 0] == pytest.approx(0.05 / (50 * 0.02), rel=1e-14)
    assert q["power"][0, 0] == pytest.approx(
        1.5 * (0.05 / (50 * 0.02)) ** 2, rel=1e-14
    )  # copper only at v = 0


def test_hold_against_gravity_draws_only_copper_loss(motors):
    """At rest P = R (tau / (k_t N))^2: the whole electrical energy is copper loss."""
    a = motors.start_rad
    cp = np.tile(a[:, None], (1, 10))
    Tt = 0.8
    tau = actuator_torques(motors, a, np.zeros(3), np.zeros(3), "complete")
    act = motors.actuator_parameters
    expected = Tt * np.sum(act[:, 5] * (tau / (act[:, 4] * act[:, 0])) ** 2)
    assert expected > 0.1
    assert energy(motors, "complete", cp, Tt, "electrical") == pytest.approx(expected, rel=1e-12)
    assert energy(motors, "complete", cp, Tt, "absolute") == pytest.approx(0.0, abs=1e-15)


def test_energy_balance_on_the_fine_grid(motors):
    """Electrical energy in = potential-energy change + copper + friction (rest to rest)."""
    cp, Tt = motors.initial_control_points_rad, motors.trajectory.initial_time
    t = np.linspace(0.0, Tt, 30001)
    S = sample(motors, "complete", cp, Tt, t)
    split = energy_split(S.actuators, S.motor, S.t)
    dV = potential_energy(motors, motors.end_rad) - potential_energy(motors, motors.start_rad)
    losses = split.copper + split.viscous + split.coulomb
    assert split.copper > 0 and split.viscous > 0 and split.coulomb > 0
    assert split.mechanical == pytest.approx(dV, rel=1e-6)
    assert abs(split.rotor) < 1e-7  # the rotors start and end at rest
    assert split.drawn - split.braking == pytest.approx(dV + losses, rel=1e-6)
    assert split.supply == pytest.approx(split.drawn, rel=1e-15)  # regeneration none


def test_ideal_motor_with_full_regeneration_is_signed_work(motors):
    ideal = motors.replace(
        {
            "actuators.resistance": 0.0,
            "actuators.viscous": 0.0,
            "actuators.coulomb": 0.0,
            "actuators.rotor_inertia": 0.0,
            "actuators.regeneration": 1.0,
        }
    )
    cp, Tt = ideal.initial_control_points_rad, ideal.trajectory.initial_time
    el = energy(ideal, "complete", cp, Tt, "electrical")
    assert el == pytest.approx(energy(ideal, "complete", cp, Tt, "signed"), rel=1e-12)
    dV = potential_energy(ideal, ideal.end_rad) - potential_energy(ideal, ideal.start_rad)
    assert el == pytest.approx(dV, rel=1e-9)


def test_regeneration_returns_its_fraction_of_braking():
    act = _act(eta=0.6)
    P = np.array([[2.0, -1.0], [0.5, -0.5], [0.0, 3.0]])
    assert supply_power(act, P) == pytest.approx(
        np.array([[2.0, -0.6], [0.5, -0.3], [0.0, 3.0]]), rel=1e-15
    )


def test_coulomb_smoothing_within_its_stated_bound():
    """tau_c (|v| - v sgn_eps(v)) <= 0.30 tau_c eps for every v (docs: the smoothing error)."""
    eps, tc = 0.01, 0.05
    v = np.linspace(-1.0, 1.0, 200001)
    err = tc * (np.abs(v) - v * friction_sign(v, eps))
    assert err.min() >= 0.0 and 0.29 * tc * eps < err.max() <= 0.3003 * tc * eps
    assert friction_sign(np.array([0.0, 0.5, -0.5]), eps, exact=True) == pytest.approx(
        [0.0, 1.0, -1.0]
    )


def test_electrical_plan_verified_against_the_exact_coulomb_model(motors):
    sol = Planner(motors, "complete").solve(motors)
    v = sol.verification
    assert sol.ok and v.energy_split is not None
    # the NLP's smoothed quadrature and the exact non-smooth model on the 1 kHz grid agree
    assert v.energy_rel_diff < 0.01
    assert sol.optimal.E == pytest.approx(v.energy_split["supply"], rel=0.01)
    assert v.motor_peaks["current_A"] > 0.3


@pytest.mark.slow
def test_current_and_voltage_limits_bind_and_hold(motors):
    free = Planner(motors, "complete").solve(motors)
    for key, kind, factor in (
        ("actuators.limits.current", "current_A", 0.85),
        ("actuators.limits.voltage", "voltage_V", 0.8),
        ("actuators.limits.motor_torque", "motor_torque_Nm", 0.85),
    ):
        limit = factor * free.verification.motor_peaks[kind]
        tight = motors.replace({key: limit})
        sol = Planner(tight, "complete").solve(tight)
        assert sol.ok, (key, sol.status, sol.verification.violated)
        assert sol.verification.motor_peaks[kind] <= limit * (1 + 1e-6)
        assert sol.verification.motor_peaks[kind] > 0.99 * limit  # it binds
        active = [c for c in sol.active_constraints if c.name.startswith(key)]
        assert active and all(c.df_dlimit < 0 for c in active)  # looser: lower f*
        assert sol.optimal.f > free.optimal.f


def test_one_built_nlp_serves_every_actuator_value(motors):
    pl = Planner(motors, "complete")
    a = pl.solve(motors)
    b = pl.solve(motors.replace({"actuators.resistance": 4.0}))
    c = pl.solve(motors.replace({"objective.energy": "absolute"}))
    assert a.ok and b.ok and c.ok
    assert b.verification.energy_split["copper"] > 1.5 * a.verification.energy_split["copper"]
    assert c.optimal.E == pytest.approx(
        c.verification.energy_split["mechanical_absolute"], rel=0.01
    )


def test_outputs_carry_motor_columns_and_the_split(motors, tmp_path):
    out = tmp_path / "run"
    assert (
        main(
            [
                "solve",
                "--problem",
                "capaman_prototype_motors",
                "--start",
                "initial",
                "--no-plots",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    for name in ("tau_m_1 [N m]", "I_2 [A]", "U_3 [V]", "P_el_1 [W]"):
        assert name in header
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    i1 = data[:, header.index("I_1 [A]")]
    u1 = data[:, header.index("U_1 [V]")]
    assert data[:, header.index("P_el_1 [W]")] == pytest.approx(u1 * i1, rel=1e-12, abs=1e-15)
    summary = (out / "summary.md").read_text()
    assert "copper loss" in summary and "net from the supply" in summary
    sol = json.loads((out / "solution.json").read_text())
    assert sol["verification"]["energy_split"]["copper"] > 0
    assert sol["problem"]["actuators"]["gear_ratio"] == [66.0, 66.0, 66.0]


@pytest.mark.parametrize(
    "key, value",
    [
        ("actuators.resistance", -1.0),
        ("actuators.gear_ratio", 0.0),
        ("actuators.torque_constant", "x"),
        ("actuators.regeneration", 1.5),
        ("actuators.regeneration", "yes"),
        ("actuators.coulomb", [0.1, 0.2]),
        ("actuators.limits.current", 0.0),
        ("actuators.rotor_inertia", float("nan")),
    ],
)
def test_bad_actuator_values_name_the_key(motors, key, value):
    with pytest.raises(ProblemError) as err:
        motors.replace({key: value})
    assert err.value.key.startswith(key)


def test_bad_actuator_file_exits_2_and_writes_nothing(tmp_path, capsys):
    import yaml

    d = load_problem("capaman_prototype_motors").to_dict()
    d["actuators"]["resistence"] = 2.0  # a typo is an unknown key
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    assert main(["solve", "--problem", str(path), "--out", str(out), "--quiet"]) == 2
    assert "actuators.resistence" in capsys.readouterr().err and not out.exists()
    d = load_problem("capaman_prototype").to_dict()
    d["objective"]["energy"] = "electrical"  # electrical needs motors
    path.write_text(yaml.safe_dump(d))
    assert main(["solve", "--problem", str(path), "--out", str(out), "--quiet"]) == 2
    assert "objective.energy" in capsys.readouterr().err and not out.exists()


def test_actuators_round_trip_and_mechanical_models_unchanged(motors):
    again = motors.replace({})
    assert np.array_equal(again.actuator_parameters, motors.actuator_parameters)
    plain = load_problem("capaman_prototype")
    assert plain.actuator_parameters is None and "actuators" not in plain.to_dict()
    with pytest.raises(ProblemError, match="actuators"):
        Planner(plain, "simplified").solve(motors)  # a different structure


@pytest.mark.slow
def test_sensitivity_to_a_motor_parameter_matches_re_solves(motors):
    from capaman_nlp.studies.sensitivities import actuator_keys, sensitivity
    from capaman_nlp.studies.study import with_reference

    key = "actuators.resistance.1"
    assert key in actuator_keys(motors) and "actuators.limits.current.2" in actuator_keys(motors)
    sol, (sens,) = sensitivity(motors, "complete", keys=[key])
    assert sens.unit == "Ohm" and sens.df_dp > 0 and sens.dE_dp > 0  # more copper loss
    base = with_reference(motors, "complete")  # what sensitivity holds fixed: E0, J0 of the base
    pl = Planner(base, "complete")
    h = 0.05
    fp = pl.solve(base.replace({key: 2.18 + h})).optimal.f
    fm = pl.solve(base.replace({key: 2.18 - h})).optimal.f
    assert sens.df_dp == pytest.approx((fp - fm) / (2 * h), rel=0.02)


def test_problem_errors_survive_pickling():
    import pickle

    from capaman_nlp.exceptions import OutputError, SolverError

    for exc in (
        ProblemError("actuators.resistance", -1.0, "must be >= 0"),
        OutputError("--out", "/", "no"),
        SolverError("build_failed", "no compiler"),
    ):
        back = pickle.loads(pickle.dumps(exc))
        assert type(back) is type(exc) and str(back) == str(exc)
        assert getattr(back, "key", None) == getattr(exc, "key", None)
