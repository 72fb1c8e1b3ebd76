"""The kinematic transcription (transcription/kinematic.py): with no energy term the NLP
leaves out the dynamic rows; its optimum is the full transcription's, and a plan that
breaks a left-out limit is solved again by the full NLP.
"""

from __future__ import annotations

import numpy as np
import pytest

from capaman_nlp import Planner, ProblemError, solve
from capaman_nlp.problem import load_problem
from capaman_nlp.transcription import build_nlp
from capaman_nlp.transcription.kinematic import build_kinematic_nlp, kinematic_eligible


@pytest.fixture(scope="module")
def min_time():
    return load_problem("min_time").replace(
        {"limits.torque": None, "trajectory.control_points": 12}
    )


def test_it_leaves_out_the_dynamic_rows_and_keeps_the_full_layout(min_time):
    kin, full = build_kinematic_nlp(min_time, "complete"), build_nlp(min_time, "complete")
    assert list(kin.groups.entries) == list(full.groups.entries)  # the same groups, in order
    for g in ("power", "torque", "stroke", "reach"):
        assert kin.groups.entries[g][1][1] == 0 < full.groups.entries[g][1][1]
    for g in ("jerk", "velocity", "acceleration", "jerk_limit"):
        assert kin.groups.entries[g][1] == full.groups.entries[g][1]
    assert kin.blocks.entries["pp"][1][1] == 0 and kin.blocks.size < full.blocks.size / 5
    # f, E, Tt, J of one plan are the full NLP's: E by the same node quadrature
    plan = kin.initial_plan(min_time)
    a, b = kin.metrics(*plan), full.metrics(*plan)
    assert (a.f, a.E, a.Tt, a.J) == pytest.approx((b.f, b.E, b.Tt, b.J), rel=1e-12)


def test_it_needs_no_energy_term(min_time):
    assert kinematic_eligible(min_time)
    with pytest.raises(ProblemError) as e:
        build_kinematic_nlp(min_time.replace({"objective.weights": [0.1, 0.9, 0.0]}))
    assert e.value.key == "objective.weights.0"


@pytest.mark.parametrize("n", [12, pytest.param(20, marks=pytest.mark.slow)])
def test_the_kinematic_optimum_is_the_full_one(min_time, n):
    p = min_time.replace({"trajectory.control_points": n})
    kin = solve(p, "complete", start="initial", transcription="kinematic")
    full = solve(p, "complete", start="initial", transcription="full")
    assert kin.solver.transcription == "kinematic" and full.solver.transcription == "full"
    assert kin.status == full.status == "optimal"
    assert kin.optimal.Tt == pytest.approx(full.optimal.Tt, abs=1e-6)
    assert kin.verification.ok  # verified on the complete model's grid: torques, strokes, reach


def test_a_binding_torque_limit_sends_the_plan_to_the_full_nlp(min_time):
    p = min_time.replace(
        {"limits.torque": [-0.7, 0.7]}
    )  # binds: the kinematic plan peaks at 0.87 N m
    kin = solve(p, "complete", start="initial", transcription="kinematic")
    full = solve(p, "complete", start="initial", transcription="full")
    assert kin.solver.transcription == "kinematic, then full" and kin.ok
    assert kin.optimal.Tt == pytest.approx(full.optimal.Tt, abs=1e-6)
    # by default the linear programs' plan comes first, breaks the torque limit on the grid,
    # and the full NLP starts from it
    auto = solve(p, "complete", start="initial")
    assert auto.solver.transcription == "linear, then full" and auto.ok
    assert [st.stage for st in auto.stages] == ["lp", "ipopt"]
    assert auto.stages[0].status == "limit_violated"
    assert auto.optimal.Tt == pytest.approx(full.optimal.Tt, abs=1e-6)
    assert max(auto.verification.peak_torque_Nm) <= 0.7 * (1 + 1e-6)
    assert any(c.kind == "torque" for c in auto.active_constraints)


def test_a_kinematic_planner_solves_an_energy_problem_with_the_full_nlp(min_time):
    planner = Planner(min_time, "complete", transcription="auto")
    assert planner.nlp.kinematic
    sol = planner.solve(min_time.replace({"objective.weights": [0.5, 0.5, 0.0]}))
    assert sol.solver.transcription == "full" and sol.ok
    assert not Planner(
        min_time.replace({"objective.weights": [0.5, 0.5, 0.0]}), transcription="auto"
    ).nlp.kinematic


def test_a_task_is_transcribed_kinematically_too():
    p = load_problem("pick_and_place").replace(
        {"objective.weights": [0.0, 0.7, 0.3], "limits.torque": None}
    )
    kin = solve(p, "simplified", start="initial")
    full = solve(p, "simplified", start="initial", transcription="full")
    assert kin.solver.transcription == "kinematic" and kin.ok and full.ok
    assert kin.optimal.f == pytest.approx(full.optimal.f, rel=1e-6)
    assert np.allclose(kin.segment_times, full.segment_times, atol=1e-5)


def test_a_cycle_with_a_run_in_is_transcribed_kinematically_with_its_periods():
    p = load_problem("pick_and_place").replace(
        {
            "trajectory.rest_at_start": False,
            "trajectory.run_in": True,
            "trajectory.periods": 2,
            "objective.weights": [0.0, 0.6, 0.4],
            "limits.torque": None,
        }
    )
    kin = solve(p, "simplified", start="initial")
    full = solve(p, "simplified", start="initial", transcription="full")
    assert kin.solver.transcription == "kinematic" and kin.ok
    assert kin.verification.task["cycle_wrap"] <= 1e-9  # the periods are one cycle
    assert kin.optimal.f == pytest.approx(full.optimal.f, rel=1e-8)


# ------------------------------------------------------------------ coarse to fine (start="coarse")
def test_refit_is_exact_where_the_knots_nest():
    from capaman_nlp.model.bspline import ClampedBSpline, refit

    cp = np.random.default_rng(0).normal(size=(3, 8))
    cp[:, :3], cp[:, -3:] = cp[:, :1], cp[:, -1:]
    u = np.linspace(0.0, 1.0, 1001)
    fine = refit(cp, 3, 13, 3)  # 5 spans -> 10: knot insertion
    assert (
        np.abs(
            ClampedBSpline(13, 3).basis_matrix(u) @ fine.T
            - ClampedBSpline(8, 3).basis_matrix(u) @ cp.T
        ).max()
        < 1e-12
    )
    assert np.array_equal(fine[:, :3], cp[:, :3]) and np.array_equal(fine[:, -3:], cp[:, -3:])


@pytest.mark.slow  # the paper's four cases, each solved twice at 20 control points
@pytest.mark.parametrize(
    "name, model",
    [
        ("capaman_prototype", "simplified"),
        ("capaman_prototype", "complete"),
        ("robust_hypothetical", "simplified"),
        ("robust_hypothetical", "complete"),
    ],
)
def test_coarse_to_fine_reaches_the_direct_optimum(name, model):
    p = load_problem(name).replace({"trajectory.control_points": 20})
    direct = solve(p, model, start="initial")
    coarse = solve(p, model, start="coarse")
    assert [st.stage for st in coarse.stages] == ["coarse", "ipopt"] and coarse.ok
    assert coarse.optimal.f == pytest.approx(direct.optimal.f, rel=1e-6)
