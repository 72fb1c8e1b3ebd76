"""MuJoCo replay (extra 'sim'; skipped without it): the MJCF matches the model, a static
hold stays put, the complete-model plan tracks, the wrong model does not.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from helpers import ROOT, cli, random_machine, reachable_angles  # noqa: E402

from capaman_nlp import save_solution, solve  # noqa: E402
from capaman_nlp.model import actuator_torques, platform_pose  # noqa: E402
from capaman_nlp.problem import load_problem  # noqa: E402
from capaman_nlp.sim.replay import Replay, replay  # noqa: E402
from capaman_nlp.sim.replay_report import TOLERANCE_DEG  # noqa: E402


@pytest.fixture(scope="module")
def plan(proto):
    return solve(proto, "complete", start="initial")


@pytest.mark.parametrize("model", ["simplified", "complete"])
def test_mass_properties(proto, model):
    sim = Replay(proto, model)
    m = proto.masses
    from capaman_nlp.sim.replay import TINY_MASS

    legs = 3 * (2 * m.crank + m.coupler + m.bar) if model == "complete" else 12 * TINY_MASS
    assert sim.model.body_mass.sum() == pytest.approx(m.platform + legs, rel=1e-12)
    assert sim.model.body("platform").mass[0] == pytest.approx(m.platform)
    np.testing.assert_allclose(
        sim.model.body("platform").inertia, proto.platform_inertia, rtol=1e-12
    )


@pytest.mark.parametrize("machine", ["proto", 5])
def test_pose_matches_platform_pose(machine, request):
    problem = (
        request.getfixturevalue(machine) if isinstance(machine, str) else random_machine(machine)
    )
    sim = Replay(problem, "complete")
    for a in reachable_angles(problem, np.random.default_rng(0), 5):
        sim.set_state(a, np.zeros(3))
        P, R, s = platform_pose(problem, a)
        np.testing.assert_allclose(sim.platform_position(), P, atol=1e-14)
        np.testing.assert_allclose(
            sim.data.xmat[sim.model.body("platform").id].reshape(3, 3), R, atol=1e-12
        )
        assert sim.closure_residual() < 1e-12


def test_static_hold_stays_put(proto):
    a = np.radians([75.0, 100.0, 88.0])
    hold = actuator_torques(proto, a, np.zeros(3), np.zeros(3), "complete")
    sim = Replay(proto, "complete")
    sim.set_state(a, np.zeros(3))
    sim.data.ctrl[:] = hold
    for _ in range(2000):  # 0.2 s
        mujoco.mj_step(sim.model, sim.data)
    assert np.degrees(np.abs(sim.alpha() - a)).max() < 1e-6


def test_complete_plan_tracks_and_wrong_model_does_not(proto, plan):
    right = replay(proto, plan.control_points, plan.travel_time, "complete")
    wrong = replay(
        proto, plan.control_points, plan.travel_time, "complete", torque_model="simplified"
    )
    assert max(right.alpha_error_deg) < TOLERANCE_DEG
    assert right.closure_residual_m < 1e-8
    assert max(wrong.alpha_error_deg) > 1.0  # legs' inertia left out: visibly off


def test_simplified_plan_tracks_on_the_platform_only_mechanism(robust):
    """Simplified plan, simplified mechanism (negligible legs whose small torques are added)."""
    sol = solve(robust, "simplified", start="initial")
    right = replay(robust, sol.control_points, sol.travel_time, "simplified")
    wrong = replay(
        robust, sol.control_points, sol.travel_time, "simplified", torque_model="complete"
    )
    assert max(right.alpha_error_deg) < TOLERANCE_DEG
    assert max(wrong.alpha_error_deg) > 1.0


@pytest.mark.slow
def test_cli_replay(plan, tmp_path):
    save_solution(plan, tmp_path / "run", plots=False)
    r = cli("replay", str(tmp_path / "run"), cwd=ROOT)
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / "run" / "replay" / "replay.json").read_text())
    assert d["tracks"] and d["plan"]["max_alpha_error_deg"] < TOLERANCE_DEG
    assert d["wrong_model"]["max_alpha_error_deg"] > 1.0
    assert (tmp_path / "run" / "replay" / "replay_angles.png").exists()
    xml = (tmp_path / "run" / "replay" / "model.xml").read_text()
    assert mujoco.MjModel.from_xml_string(xml).nq > 0  # the saved MJCF loads


def mujoco_inverse_dynamics(sim, problem, a, da, dda):
    """Tau = J^T (M qacc + bias) with MuJoCo's mass matrix and bias forces, J = dqvel/dalpha'
    from the closed-form kinematics (docs/model.md): virtual power on MuJoCo's own model of every
    body.
    """
    from capaman_nlp.model.kinematics import platform_motion

    m, d = sim.model, sim.data
    sim.set_state(a, da)
    nv = m.nv
    J = np.zeros((nv, 3))
    mo = platform_motion(problem, a, da, dda)
    R = mo["R"]
    v0 = m.joint("platform").dofadr[0]
    for k in range(3):
        e = np.eye(3)[k]
        col = platform_motion(problem, a, e, np.zeros(3))
        J[m.joint(f"alpha{k}").dofadr[0], k] = 1
        J[m.joint(f"follower{k}").dofadr[0], k] = 1
        J[m.joint(f"coupler{k}").dofadr[0], k] = -1
        for i in range(3):
            J[m.joint(f"s{i}").dofadr[0], k] = col["ds"][i]
        J[v0 : v0 + 3, k] = col["v"]
        J[v0 + 3 : v0 + 6, k] = R.T @ col["omega"]
    qacc = np.zeros(nv)
    for i in range(3):
        qacc[m.joint(f"alpha{i}").dofadr[0]] = dda[i]
        qacc[m.joint(f"follower{i}").dofadr[0]] = dda[i]
        qacc[m.joint(f"coupler{i}").dofadr[0]] = -dda[i]
        qacc[m.joint(f"s{i}").dofadr[0]] = mo["dds"][i]
    qacc[v0 : v0 + 3] = mo["a"]
    qacc[v0 + 3 : v0 + 6] = R.T @ mo["domega"]  # d/dt (R^T w) = R^T w'
    Mqacc = np.zeros(nv)
    mujoco.mj_mulM(m, d, Mqacc, qacc)
    return J.T @ (Mqacc + d.qfrc_bias)


@pytest.mark.parametrize("machine", ["proto", "robust", 6])
def test_torques_match_mujoco_inverse_dynamics(machine, request):
    problem = (
        request.getfixturevalue(machine) if isinstance(machine, str) else random_machine(machine)
    )
    sim = Replay(problem, "complete")
    rng = np.random.default_rng(3)
    for a in reachable_angles(problem, rng, 5):
        da, dda = rng.normal(size=3) * 2, rng.normal(size=3) * 30
        ours = actuator_torques(problem, a, da, dda, "complete")
        theirs = mujoco_inverse_dynamics(sim, problem, a, da, dda)
        # 4e-11 measured; the 1e-13 kg m^2 axial inertia of the MJCF rods is the residue
        assert np.abs(ours - theirs).max() <= 1e-9 * max(1.0, np.abs(ours).max())


@pytest.mark.slow
def test_multi_segment_task_replays(tmp_path):
    """A cycle with a fly-through waypoint and a stop with dwell, replayed open loop end to end."""
    from capaman_nlp.planning.planner import Planner

    task = load_problem("pick_and_place")
    sol = Planner(task, "complete").solve(task)
    assert sol.ok
    r = replay(task, sol.control_points, sol.travel_time, "complete", path=sol.path)
    assert r.t[-1] == pytest.approx(sol.travel_time, rel=1e-12)  # the whole task, dwell included
    assert max(r.alpha_error_deg) < TOLERANCE_DEG and r.closure_residual_m < 1e-8


def test_an_unstable_simulation_writes_no_log_file_into_the_working_directory(
    tmp_path, monkeypatch
):
    """MuJoCo appends its warnings to MUJOCO_LOG.TXT in the working directory unless a
    handler takes them: a file the user never asked for (a diverging execution left one).
    """
    from capaman_nlp.sim.replay import WARNINGS, _mujoco

    monkeypatch.chdir(tmp_path)
    mj = _mujoco()
    m = mj.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint type='hinge'/><geom size='.1'/></body>"
        "</worldbody></mujoco>"
    )
    d = mj.MjData(m)
    d.qvel[:] = 1e30
    mj.mj_step(m, d)
    assert "unstable" in WARNINGS[-1]
    assert list(tmp_path.iterdir()) == []
