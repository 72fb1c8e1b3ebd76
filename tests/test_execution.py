"""Closed-loop execution in MuJoCo (extra 'sim'; skipped without it): computed torque with a
perfect model tracks as open loop does with no feedback to speak of, model error needs
feedback and stays bounded, PD alone tracks worse, saturation is reported, a task runs
without resets, and --perturb changes exactly what it names (docs/execution.md).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from capaman_nlp import ProblemError, load_problem, save_solution, solve  # noqa: E402
from capaman_nlp.cli import main  # noqa: E402
from capaman_nlp.model.kinematics import platform_motion  # noqa: E402
from capaman_nlp.sim import Execution, crank_inertia, execute, perturbed  # noqa: E402
from capaman_nlp.sim.control import Saturation  # noqa: E402
from capaman_nlp.sim.perturb import _leaves  # noqa: E402
from capaman_nlp.sim.replay import Replay, replay  # noqa: E402

SETTLE = 0.1  # s: a short settle window keeps the tests fast


@pytest.fixture(scope="module")
def plan(proto):
    return solve(proto, "complete", start="initial")


@pytest.fixture(scope="module")
def runs(plan):
    """The prototype's plan executed four ways on the complete mechanism."""
    return {
        "open-loop": execute(plan, "open-loop", settle=SETTLE),
        "computed-torque": execute(plan, settle=SETTLE),
        "pd": execute(plan, "pd", settle=SETTLE),
        "payload": execute(plan, perturb={"masses.payload": 0.5}, settle=SETTLE),
    }


def test_perfect_model_tracks_within_open_loop_with_negligible_feedback(plan, runs, proto):
    ol, ct = runs["open-loop"], runs["computed-torque"]
    check = replay(proto, plan.control_points, plan.travel_time, "complete")  # the open-loop check
    # the open-loop execution is the check's run (every step instead of every 10th sampled)
    assert ol.alpha_max_total_deg == pytest.approx(max(check.alpha_error_deg), rel=1e-6)
    assert ct.alpha_max_total_deg <= ol.alpha_max_total_deg
    assert ct.platform_max_mm <= ol.platform_max_mm
    assert ct.feedback_share_total < 1e-6
    assert max(ct.peak_feedback) < 1e-4  # N m, against ~0.8 N m of plan
    assert sum(ct.mechanical_energy) == pytest.approx(sum(ct.mechanical_energy_plan), rel=1e-5)
    assert sum(ct.mechanical_energy_plan) == pytest.approx(
        plan.optimal.E, rel=1e-3
    )  # the plan's own E
    assert ct.settle_s == 0.0 and ct.closure_residual_m < 1e-8 and ct.diverged_s is None


def test_payload_error_needs_feedback_and_stays_bounded(runs):
    ct, err = runs["computed-torque"], runs["payload"]
    assert (
        err.feedback_share_total > 1e4 * ct.feedback_share_total and err.feedback_share_total > 1e-3
    )
    assert err.alpha_max_total_deg > 100 * ct.alpha_max_total_deg
    assert err.alpha_max_total_deg < 0.5  # 17 % of the moving mass, 10 Hz: bounded
    assert err.settle_s is not None and err.settle_peak_mm < 0.1
    assert sum(err.mechanical_energy) > sum(
        err.mechanical_energy_plan
    )  # the heavier platform costs work
    assert err.perturbed[0].key == "masses.payload" and err.perturbed[0].value == 0.5


def test_pd_alone_tracks_worse_than_computed_torque(runs):
    pd, ct, err = runs["pd"], runs["computed-torque"], runs["payload"]
    assert (
        pd.alpha_max_total_deg > ct.alpha_max_total_deg
        and pd.alpha_rms_total_deg > ct.alpha_rms_total_deg
    )
    assert (
        pd.alpha_max_total_deg > err.alpha_max_total_deg
    )  # worse than computed torque with a wrong payload
    assert pd.feedback_share_total > ct.feedback_share_total


def test_gains_from_the_bandwidth_and_mujocos_mass_matrix(plan, proto, runs):
    ct = runs["computed-torque"]
    w = 2 * np.pi * 10.0
    np.testing.assert_allclose(ct.kp, np.array(ct.crank_inertia) * w**2, rtol=1e-12)
    np.testing.assert_allclose(ct.kd, 2 * np.array(ct.crank_inertia) * w, rtol=1e-12)
    # M(alpha) from inverse dynamics is MuJoCo's mass matrix mapped to the cranks, J^T M J
    sim = Replay(proto, "complete")
    a = proto.start_rad
    sim.set_state(a, np.zeros(3))
    m = sim.model
    J = np.zeros((m.nv, 3))
    v0 = m.joint("platform").dofadr[0]
    R = platform_motion(proto, a, np.zeros(3), np.zeros(3))["R"]
    for k in range(3):
        col = platform_motion(proto, a, np.eye(3)[k], np.zeros(3))
        for name, sign in (("alpha", 1), ("follower", 1), ("coupler", -1)):
            J[m.joint(f"{name}{k}").dofadr[0], k] = sign
        for i in range(3):
            J[m.joint(f"s{i}").dofadr[0], k] = col["ds"][i]
        J[v0 : v0 + 3, k], J[v0 + 3 : v0 + 6, k] = col["v"], R.T @ col["omega"]
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, sim.data, M)
    np.testing.assert_allclose(crank_inertia(proto, a), J.T @ M @ J, rtol=1e-8, atol=1e-10)
    assert explicit_gains(plan).kp == (20.0, 30.0, 40.0)


def explicit_gains(plan) -> Execution:
    return execute(plan, kp=[20.0, 30.0, 40.0], kd=1.0, settle=0.0, keep_series=False)


def test_a_saturating_torque_limit_is_reported_with_its_duration(plan):
    # leg 2 needs 0.68 N m to hold the start pose and 0.76 N m at its peak
    ex = execute(plan, perturb=["limits.torque.1=[-0.72, 0.72]"], settle=SETTLE)
    s = ex.series
    at_limit = np.isclose(np.abs(s.applied[1]), 0.72, rtol=0, atol=1e-12)
    assert 0 < ex.saturated_s[1] < 0.2
    assert ex.saturated_s[1] == pytest.approx(at_limit.sum() * ex.dt, rel=1e-9)
    assert ex.saturated_s[0] == ex.saturated_s[2] == 0
    assert ex.saturation_limits == ((), ("torque",), ())
    assert ex.saturation_max[1] > 0.02 and ex.peak_torque[1] == pytest.approx(0.72)
    assert ex.alpha_max_total_deg < 1.0  # it recovers


def test_motor_limits_saturate_through_the_motor_equations():
    """Voltage |k_t N alpha' + R I| <= U: the bound moves with the crank rate; electrical energy
    reported.
    """
    p = load_problem("capaman_prototype_motors")
    sol = solve(p, "complete", start="initial")
    ex = execute(
        sol, perturb=["actuators.limits.voltage=3"], settle=SETTLE
    )  # the plan needs 3.26 V on leg 2
    assert (
        ex.saturated_s[1] > 0 and ex.saturation_limits[1] == ("voltage",) and ex.saturated_s[0] == 0
    )
    assert ex.electrical_energy is not None and ex.electrical_energy_plan is not None
    assert sum(ex.electrical_energy_plan) == pytest.approx(
        sol.verification.energy_split["supply"], rel=2e-3
    )
    sat = Saturation(p.replace({"actuators.limits": {"voltage": 3.0}}))
    lo, hi = sat.bounds(np.array([1.0, 0.0, -1.0]))
    nkt, R = 66 * 0.0234, 2.18
    assert hi[0] == pytest.approx((3.0 - nkt) / R * nkt) and lo[2] == pytest.approx(
        (-3.0 + nkt) / R * nkt
    )
    assert hi[1] == pytest.approx(
        min(3.0 / R * nkt, 3.0 * nkt, 0.05 * 66)
    )  # voltage, current, motor torque


@pytest.mark.slow
def test_a_task_runs_continuously_and_reports_each_point():
    from capaman_nlp.planning.planner import Planner

    task = load_problem("pick_and_place")
    sol = Planner(task, "complete").solve(task)
    ex = execute(sol, perturb={"masses.payload": "+20%"}, settle=0.05)
    s, h, path = ex.series, ex.dt, sol.path
    assert ex.motion_time == pytest.approx(sol.travel_time, rel=1e-12)
    vmax, amax = np.abs(np.diff(s.dalpha, axis=1)).max() / h, np.abs(s.dalpha).max()
    for t in sorted(
        {*path.starts, *path.arrivals} - {0.0, path.total}
    ):  # every segment and dwell boundary
        k = int(round(t / h))
        # not reset to the plan's state there (a reset zeroes the error), and no jump
        assert np.degrees(np.abs(s.alpha[:, k] - s.alpha_ref[:, k])).max() > 1e-6
        assert np.abs(s.alpha[:, k + 1] - s.alpha[:, k]).max() <= 1.01 * amax * h
        assert np.abs(s.dalpha[:, k + 1] - s.dalpha[:, k]).max() <= 1.01 * vmax * h
    assert [p.t for p in ex.waypoints] == pytest.approx(list(path.arrivals))
    assert len(ex.dwells) == 1 and ex.dwells[0].end - ex.dwells[0].start == pytest.approx(0.2)
    assert max(max(p.alpha_error_deg) for p in ex.waypoints) < 0.05
    assert ex.dwells[0].platform_max_mm < 0.05


def test_the_perturbed_mechanism_differs_exactly_in_the_given_keys(proto):
    given = ["masses.payload=0.5", "geometry.h=+0.002", "masses.bar=90%", "masses.crank=-10%"]
    real, changes = perturbed(proto, given)
    before, after = _leaves(proto.to_dict()), _leaves(real.to_dict())
    assert {k for k in before if before[k] != after[k]} == {
        "masses.payload",
        "geometry.h",
        "masses.bar",
        "masses.crank",
    }
    assert (after["masses.payload"], after["masses.bar"]) == (0.5, pytest.approx(0.09))
    assert after["geometry.h"] == pytest.approx(0.118) and after["masses.crank"] == pytest.approx(
        0.0927
    )
    assert [c.key for c in changes] == [
        "masses.payload",
        "geometry.h",
        "masses.bar",
        "masses.crank",
    ]
    diff = real.model_parameters - proto.model_parameters
    assert set(np.nonzero(diff)[0]) == {2, 5, 6, 8}  # h, M, m_b, m_h
    body = (
        Replay(real, "complete").model.body_mass.sum()
        - Replay(proto, "complete").model.body_mass.sum()
    )
    assert body == pytest.approx(0.5 - 3 * 0.01 - 6 * 0.0103)
    # a key whose default follows it is listed as following (the plate inertia follows the
    # platform mass)
    _, changes = perturbed(proto, {"masses.platform": "+10%"})
    assert changes[0].value == pytest.approx(3.2032) and all(c.given is None for c in changes[1:])
    assert {c.key for c in changes[1:]} == {
        "platform_inertia.0",
        "platform_inertia.1",
        "platform_inertia.2",
    }
    with pytest.raises(dataclasses.FrozenInstanceError):
        changes[0].value = 1.0  # type: ignore[misc]


@pytest.fixture(scope="module")
def run(plan, tmp_path_factory):
    folder = tmp_path_factory.mktemp("exec") / "run"
    save_solution(plan, folder, plots=False)
    return folder


@pytest.mark.parametrize(
    "item, key",
    [
        ("masses.payloadx=0.5", "--perturb masses.payloadx"),  # no such key
        ("trajectory.initial_time=1", "--perturb trajectory.initial_time"),  # not the machine's
        ("masses.payload=abc", "--perturb masses.payload"),  # not a value
        ("masses.payload=-1", "--perturb masses.payload"),  # an offset to a negative mass
        ("masses.payload=+20%", "--perturb masses.payload"),  # relative change of zero
        ("geometry.b=[1, 2]", "--perturb geometry.b"),  # a list for a number
        ("masses.payload", "--perturb"),  # no value
    ],
)
def test_a_bad_perturbation_exits_2_naming_it(run, item, key, capsys, tmp_path):
    out = tmp_path / "out"
    assert main(["replay", str(run), "--out", str(out), "--perturb", item, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {key} = ") and len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.slow
def test_cli_replay_writes_the_execution(run, capsys):
    out = run / "replay-pd"
    assert (
        main(
            [
                "replay",
                str(run),
                "--out",
                str(out),
                "--control",
                "pd",
                "--settle",
                "0.05",
                "--bandwidth",
                "15",
                "--perturb",
                "masses.platform=+10%",
                "--perturb",
                "geometry.h=+0.001",
                "--quiet",
            ]
        )
        == 0
    )
    d = json.loads((out / "replay.json").read_text())
    assert (
        d["tracks"] and d["wrong_model"]["max_alpha_error_deg"] > 1.0
    )  # the open-loop check, unchanged
    ex = d["execution"]
    assert ex["control"] == "pd" and ex["bandwidth"] == 15 and ex["settle_window"] == 0.05
    assert ex["perturbed"]["geometry.h"]["value"] == pytest.approx(0.117)
    assert ex["perturbed"]["masses.platform"] == {
        "given": "+10%",
        "nominal": 2.912,
        "value": pytest.approx(3.2032),
    }
    assert ex["platform_max_mm"] > 0.5  # 1 mm taller bars: the platform is higher
    md = (out / "replay.md").read_text()
    assert (
        "## Execution: pd on the complete mechanism" in md and "`geometry.h` 0.116 -> 0.117" in md
    )
    assert (out / "execution.png").stat().st_size > 10_000
    assert main(["replay", str(run), "--out", str(out), "--kp", "1", "2", "--quiet"]) == 2
    assert "--kp = [1.0, 2.0]" in capsys.readouterr().err


def test_bad_settings_name_their_argument(plan):
    for kw, key in (
        ({"control": "pid"}, "control"),
        ({"bandwidth": 0.0}, "bandwidth"),
        ({"cycles": 2}, "cycles"),
        ({"noise_deg": -1.0}, "noise_deg"),
        ({"mechanism": "legs"}, "mechanism"),
        ({"dt": 1.0}, "dt"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
    ):
        with pytest.raises(ProblemError) as e:
            execute(plan, settle=0.0, **kw)
        assert e.value.key == key


def test_a_diverging_run_stops_and_holds_its_last_state(plan):
    """Gains far beyond the step's stability (w dt ~ 28 against RK4's 2.8) make MuJoCo find the
    accelerations unbounded and reset its state: the run stops there, the rows after it hold
    the last state at rest and no torque (docs/execution.md#discretisation).
    """
    ex = execute(plan, kp=1e5, kd=1e3, dt=1e-2, settle=0.1, perturb=["limits.torque=[-1000, 1000]"])
    assert ex.diverged_s is not None and 0 < ex.diverged_s < ex.motion_time
    s, k = ex.series, int(round(ex.diverged_s / ex.dt))
    assert (s.alpha[:, k:] == s.alpha[:, k - 1 : k]).all() and (s.dalpha[:, k:] == 0).all()
    assert (s.applied[:, k - 1 :] == 0).all() and (s.feedback[:, k - 1 :] == 0).all()
    assert np.abs(s.applied[:, : k - 1]).max() > 0


def test_the_steps_land_on_the_motions_end_and_the_window_keeps_the_step():
    from capaman_nlp.sim.reference import Steps, reference

    path = load_problem("pick_and_place").initial_path
    s = Steps.of(path, 3, 0.25, 1e-4)
    assert s.motion == pytest.approx(3 * path.total, rel=1e-14) and s.h * s.n == pytest.approx(
        s.motion, rel=1e-14
    )
    assert len(s.t) - 1 - s.n == round(0.25 / s.h) and np.allclose(
        np.diff(s.t), s.h, rtol=1e-9, atol=0
    )
    assert np.allclose(s.middles, s.t[:-1] + s.h / 2, rtol=0, atol=1e-12)
    a, da, dda = reference(path, s.t, s.motion)
    np.testing.assert_allclose(
        a[:, s.n :], a[:, -1:] + 0 * a[:, s.n :], atol=1e-12
    )  # the end pose, held
    assert not da[:, s.n + 1 :].any() and not dda[:, s.n + 1 :].any()
    k = int(round(path.total / s.h))  # the second cycle starts where the first did
    np.testing.assert_allclose(a[:, k], a[:, 0], atol=1e-12)


def test_each_cycle_reports_its_points_and_dwells_once():
    """A later cycle's start is the earlier one's end: reported once; each point at its nearest
    step.
    """
    from capaman_nlp.sim.task_errors import task_errors

    path, h = load_problem("pick_and_place").initial_path, 1e-3
    t = np.arange(int(round(2 * path.total / h)) + 11) * h
    points, dwells = task_errors(
        path, 2, h, np.vstack([t, 2 * t, 3 * t]), 10 * t
    )  # errors growing with t
    S = len(path.arrivals)
    assert [(p.cycle, p.point) for p in points] == [(1, j) for j in range(S)] + [
        (2, j) for j in range(1, S)
    ]
    assert [p.t for p in points] == pytest.approx(
        [*path.arrivals, *(path.total + path.arrivals[1:])]
    )
    for p in points:
        k = int(round(p.t / h))
        assert (
            p.alpha_error_deg == pytest.approx((t[k], 2 * t[k], 3 * t[k]))
            and p.platform_error_mm == 10 * t[k]
        )
    assert [(d.cycle, d.point) for d in dwells] == [(1, 2), (2, 2)]
    for d in dwells:
        k1 = int(round(d.end / h))
        assert (
            d.end - d.start == pytest.approx(0.2)
            and d.platform_max_mm == d.platform_end_mm == 10 * t[k1]
        )
        assert d.alpha_max_deg == pytest.approx((t[k1], 2 * t[k1], 3 * t[k1]))


def test_the_saturation_log_counts_each_clipped_step(proto):
    from capaman_nlp.sim.saturation import SaturationLog

    bounds = Saturation(proto)
    log = SaturationLog(bounds, 1e-3)
    tau = log.clip(np.array([bounds.hi[0] + 0.5, 0.0, bounds.lo[2] - 0.25]), np.zeros(3))
    log.clip(np.array([bounds.hi[0] + 0.1, 0.0, 0.0]), np.zeros(3))
    np.testing.assert_array_equal(tau, [bounds.hi[0], 0.0, bounds.lo[2]])
    np.testing.assert_allclose(log.saturated_s, [2e-3, 0.0, 1e-3], rtol=1e-12)
    np.testing.assert_allclose(log.excess, [0.5, 0.0, 0.25], rtol=1e-12)
    assert log.limit_names() == (("torque",), (), ("torque",))


@pytest.mark.slow
def test_noise_is_seeded_and_a_slower_loop_tracks_worse(plan):
    a, b = (
        execute(plan, noise_deg=0.01, seed=1, settle=SETTLE, keep_series=False) for _ in range(2)
    )
    c = execute(plan, noise_deg=0.01, seed=2, settle=SETTLE, keep_series=False)
    assert a.alpha_rms_total_deg == b.alpha_rms_total_deg != c.alpha_rms_total_deg
    assert 1e-4 < a.alpha_rms_total_deg < 0.01
    slow = execute(
        plan, perturb={"masses.payload": 0.5}, control_rate=100.0, settle=SETTLE, keep_series=False
    )
    fast = execute(plan, perturb={"masses.payload": 0.5}, settle=SETTLE, keep_series=False)
    assert (
        slow.control_rate == pytest.approx(100.0, rel=1e-3)
        and slow.alpha_max_total_deg > fast.alpha_max_total_deg
    )


@pytest.mark.slow
def test_paper_execute_writes_a_table_a_figure_and_a_conclusion(proto, tmp_path):
    from capaman_nlp.sim.paper_execution import CONDITIONS, execute_paper

    sols = {
        ("capaman_prototype", m): solve(proto, m, start="initial")
        for m in ("simplified", "complete")
    }
    section = execute_paper(sols, tmp_path)
    rows = [
        line
        for line in (tmp_path / "execution.md").read_text().splitlines()
        if line.startswith("| capaman")
    ]
    assert len(rows) == 2 * len(CONDITIONS)
    assert "costs more tracking than any of these mass errors" in section
    assert (tmp_path / "execution.png").stat().st_size > 10_000
    assert len(json.loads((tmp_path / "execution.json").read_text())) == 2 * len(CONDITIONS)
