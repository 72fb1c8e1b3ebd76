"""Minimum time by linear programs (planning/time_optimal.py, planning/lp_solution.py): the
steps from below never pass T*, the plan is exactly feasible on the fine grid, its time is
within CUT_TOL of a proven lower bound and no longer than IPOPT's, closed forms hold, the
time limits and infeasibility are honest, and dT*/d(limit) matches finite differences.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import capaman_nlp.planning.leg_programs as lp
from capaman_nlp import ProblemError, load_problem, solve
from capaman_nlp.planning.lp_solution import lp_solution, node_energy
from capaman_nlp.planning.time_optimal import plan_min_time, time_optimal_eligible
from capaman_nlp.records import LPInfo
from capaman_nlp.reports.loading import load_solution
from capaman_nlp.transcription.kinematic import build_kinematic_nlp


@pytest.fixture(scope="module")
def min_time():
    return load_problem("min_time").replace(
        {"limits.torque": None, "trajectory.control_points": 12}
    )


def test_only_a_minimum_time_move_is_eligible(min_time):
    assert time_optimal_eligible(min_time)
    for change in (
        {"objective.weights": [0.1, 0.9, 0.0]},  # an energy term
        {"objective.weights": [0.0, 0.9, 0.1]},  # the peak jerk
        {"limits.velocity": None, "limits.acceleration": None, "limits.jerk": None},
    ):
        assert not time_optimal_eligible(min_time.replace(change))
    assert not time_optimal_eligible(load_problem("pick_and_place"))  # a task
    with pytest.raises(ProblemError) as e:
        solve(load_problem("capaman_prototype"), start="initial", transcription="linear")
    assert e.value.key == "transcription" and e.value.value == "linear"


@pytest.mark.parametrize("n", [12, 20])
def test_the_plan_is_feasible_and_no_longer_than_ipopts(min_time, n):
    p = min_time.replace({"trajectory.control_points": n})
    sol = solve(p, "complete", start="initial")
    assert isinstance(sol.solver, LPInfo) and sol.status == "optimal" and sol.verification.ok
    assert [st.stage for st in sol.stages] == ["lp"]
    lower = sol.solver.lower_bound_s
    assert lower <= sol.travel_time <= lower * (1 + lp.CUT_TOL)
    ipopt = solve(p, "complete", start="initial", transcription="kinematic")
    assert ipopt.ok and lower <= ipopt.travel_time  # no plan beats the bound, IPOPT's neither
    assert sol.travel_time <= ipopt.travel_time + 1e-9  # IPOPT's rows are tightened
    assert sol.travel_time == pytest.approx(ipopt.travel_time, rel=1e-3)
    # the exact maxima: velocity between the samples, acceleration at the knots, jerk per span
    v = sol.verification
    assert v.velocity_rad_s == v.acceleration_rad_s2 == v.jerk_limit_rad_s3 == 0.0


def test_the_steps_from_below_never_pass_the_lower_bound(min_time, monkeypatch):
    tried = []
    solve_at = lp.Leg.solve
    monkeypatch.setattr(lp.Leg, "solve", lambda self, T: tried.append(T) or solve_at(self, T))
    plan = plan_min_time(min_time)
    assert plan.status == "optimal" and len(tried) == plan.lps
    assert max(tried) <= plan.lower_bound * (1 + 1e-12)


def test_reported_metrics_are_the_nlps(min_time):
    sol = lp_solution(min_time, "complete")
    nlp = build_kinematic_nlp(min_time, "complete")
    for mine, its in (
        (sol.optimal, nlp.metrics(sol.control_points, sol.travel_time)),
        (sol.initial, nlp.metrics(*nlp.initial_plan(min_time))),
    ):
        assert (mine.f, mine.E, mine.Tt, mine.J) == pytest.approx(
            (its.f, its.E, its.Tt, its.J), rel=1e-9
        )


@pytest.mark.parametrize("boundary, n, c", [("acceleration", 11, 32.0), ("velocity", 8, 12.0)])
def test_under_a_jerk_limit_alone_it_is_the_closed_form(min_time, boundary, n, c):
    """Bang-bang jerk: T = (c d / j)^(1/3); with a = 0 ends it switches at T/4 and 3T/4,
    knots of 8 spans (n = 11).
    """
    p = min_time.replace(
        {
            "limits.velocity": None,
            "limits.acceleration": None,
            "trajectory.boundary": boundary,
            "trajectory.control_points": n,
        }
    )
    plan = plan_min_time(p)
    d = float(np.abs(p.end_rad - p.start_rad).max())
    assert plan.travel_time == pytest.approx(np.cbrt(c * d / 600.0), rel=1e-9)
    assert plan.cuts == 0  # no velocity limit, nothing to cut


def test_a_lower_time_limit_that_binds_is_the_answer(min_time):
    sol = solve(min_time.replace({"limits.time": [0.35, 0.5]}), start="initial")
    assert sol.ok and sol.travel_time == 0.35
    (a,) = sol.active_constraints
    assert (a.name, a.kind, a.side) == ("limits.time.0", "time", "lo")
    assert a.df_dlimit == pytest.approx(1.0 / 0.3)  # f = Tt / T0


def test_too_short_a_time_is_proven_infeasible(min_time):
    sol = solve(min_time.replace({"limits.time": [0.05, 0.2]}), start="initial")
    assert sol.status == "infeasible" and sol.solver.return_status == "infeasible"
    assert sol.solver.lower_bound_s > 0.2  # a certificate: the LPs' bound passes tmax


def test_both_backends_reach_the_same_time(min_time):
    a, b = plan_min_time(min_time, "highspy"), plan_min_time(min_time, "casadi")
    assert (a.backend, b.backend) == ("highspy", "casadi")
    assert a.travel_time == pytest.approx(b.travel_time, rel=1e-8)


@pytest.mark.parametrize("kind, limit", [("velocity", 1.5), ("jerk", 600.0)])
def test_the_sensitivity_of_tt_is_a_finite_difference(min_time, monkeypatch, kind, limit):
    monkeypatch.setattr(lp, "CUT_TOL", 1e-8)  # a clean difference
    p = min_time.replace({"trajectory.end_deg": [85.0, 72.0, 95.0]})  # one leg binds
    plan = plan_min_time(p)
    dT = sum(b.dT_dlimit for b in plan.binding if b.kind == kind)
    h = 1e-4 * limit
    T = [plan_min_time(p.replace({f"limits.{kind}": limit + s * h})).travel_time for s in (-1, 1)]
    assert dT < 0 and dT == pytest.approx((T[1] - T[0]) / (2 * h), rel=1e-2)


def test_a_saved_plan_reads_back_with_its_lp_record(min_time, tmp_path):
    from capaman_nlp.reports.solution_files import save_solution

    sol = solve(min_time, start="initial")
    save_solution(sol, tmp_path / "out", plots=False)
    data = json.loads((tmp_path / "out" / "solution.json").read_text())
    assert data["solver"]["name"] == "lp"
    back = load_solution(tmp_path / "out")
    assert isinstance(back.solver, LPInfo) and back.solver.lps == sol.solver.lps
    assert back.solver.lower_bound_s == sol.solver.lower_bound_s


@pytest.mark.parametrize("name", ["min_time", "capaman_prototype_motors"])
def test_node_energy_is_the_nlps_quadrature(name):
    """Mechanical work, and the motors' electrical energy with the NLP's smoothed Coulomb sign."""
    p = load_problem(name).replace({"objective.weights": [0.0, 1.0, 0.0]})
    cp, T = p.initial_control_points_rad, p.trajectory.initial_time
    E = node_energy(p, "complete", cp, T, p.transcription.nodes_per_span)
    assert E == pytest.approx(build_kinematic_nlp(p, "complete").metrics(cp, T).E, rel=1e-12)


# ------------------------------------------------------------------ found by a hostile review
def test_a_lower_time_limit_just_above_the_optimum_is_reached(min_time):
    """Two legs on one LP fit at tmin; the cuts of the first must reach the second's plan."""
    T = plan_min_time(min_time).travel_time
    sol = solve(min_time.replace({"limits.time": [T + 1e-4, 0.5]}), start="initial")
    assert sol.ok and sol.travel_time == T + 1e-4
    assert [a.name for a in sol.active_constraints] == ["limits.time.0"]


@pytest.mark.parametrize("boundary, n", [("acceleration", 7), ("velocity", 5)])
def test_the_fewest_control_points_keep_the_rows_the_ends_fix(min_time, boundary, n):
    """With the fewest points the middle knot's velocity is fixed by the ends alone: a floor
    on T, not a row to drop.
    """
    p = min_time.replace({"trajectory.control_points": n, "trajectory.boundary": boundary})
    plans = [plan_min_time(p, backend) for backend in ("highspy", "casadi")]
    for plan in plans:
        assert plan.status == "optimal"
        assert plan.lower_bound <= plan.travel_time <= plan.lower_bound * (1 + lp.CUT_TOL)
    assert plans[0].travel_time == pytest.approx(plans[1].travel_time, rel=1e-9)
    sol = solve(p, start="initial")
    assert sol.ok and [st.stage for st in sol.stages] == ["lp"]


def test_an_upper_time_limit_inside_the_stretch_is_met_or_proven_too_short(min_time):
    lower = plan_min_time(min_time).lower_bound
    short = solve(min_time.replace({"limits.time": [0.05, lower]}), start="initial")
    assert short.status == "infeasible" and short.solver.lower_bound_s > lower
    tmax = lower * (1 + 3e-6)  # above T*, below the stretched plan's time
    sol = solve(min_time.replace({"limits.time": [0.05, tmax]}), start="initial")
    assert sol.ok and sol.travel_time == tmax and sol.verification.velocity_rad_s == 0.0


def test_tied_legs_share_the_sensitivity(min_time, monkeypatch):
    """Legs 0 and 1 make the same move: the rows of both sum to dTt/dv of the common limit."""
    monkeypatch.setattr(lp, "CUT_TOL", 1e-8)
    plan = plan_min_time(min_time)
    assert {b.leg for b in plan.binding} == {0, 1}
    dT = sum(b.dT_dlimit for b in plan.binding if b.kind == "velocity")
    h = 1.5e-4
    T = [
        plan_min_time(min_time.replace({"limits.velocity": 1.5 + s * h})).travel_time
        for s in (-1, 1)
    ]
    assert dT == pytest.approx((T[1] - T[0]) / (2 * h), rel=1e-2)


def test_a_legs_velocity_peaks_are_those_of_the_control_points_given(min_time):
    """Leg.peaks keeps the last maxima for the cut and the stretch of one plan: never those
    of other control points, nor of the same array changed in place.
    """
    from capaman_nlp.planning.limit_rows import velocity_peaks

    leg = lp.legs_of(min_time, 0.3, None)[0]
    rng = np.random.default_rng(5)
    a, b = rng.standard_normal((2, 12))
    for cp in (a, b, a, a):
        assert all(map(np.array_equal, leg.peaks(cp), velocity_peaks(12, cp)))
    a[4] += 0.5
    assert all(map(np.array_equal, leg.peaks(a), velocity_peaks(12, a)))
