"""Pinned lifted variables: J when K3 = 0, the power split where K1 (c+ + c-) = 0.

The pins must leave the optimum where it was (the pinned NLP's f is the plan's f, and the
unpinned NLP reaches the same f*), and they must remove the drift that made IPOPT slow:
J went to 1e5 at K3 = 0, and eta = 1 needed 150 limited-memory iterations and the exact
fallback.
"""

from __future__ import annotations

import numpy as np
import pytest

import capaman_nlp.planning.planner as ipopt_module
from capaman_nlp.planning.planner import Planner
from capaman_nlp.problem import load_problem
from capaman_nlp.transcription.lift_pins import LiftPins

NONE = LiftPins(jerk=False, split=(False, False, False))


@pytest.fixture(scope="module")
def motors():
    return load_problem("capaman_prototype_motors")


def _ideal_regeneration(motors):
    return motors.replace({"objective.energy": "electrical", "actuators.regeneration": 1.0})


def test_what_is_pinned(proto, motors):
    assert LiftPins.of(proto) == NONE  # paper weights, absolute work
    assert LiftPins.of(proto.replace({"objective.weights": [0.6, 0.4, 0.0]})).jerk
    assert not LiftPins.of(
        proto.replace({"objective.weights": [0.6, 0.4, 0.0]}), jerk_bounded=True
    ).jerk
    assert LiftPins.of(proto.replace({"objective.weights": [0.0, 0.5, 0.5]})).split == (
        True,
        True,
        True,
    )
    assert LiftPins.of(proto.replace({"objective.energy": "signed"})).split == (
        True,
        True,
        True,
    )  # c- = -c+
    assert (
        LiftPins.of(proto.replace({"objective.energy": "positive"})) == NONE
    )  # c+ + c- = 1: pp + pm costs
    assert LiftPins.of(_ideal_regeneration(motors)).split == (True, True, True)
    per_leg = motors.replace(
        {"objective.energy": "electrical", "actuators.regeneration": [1.0, 0.6, 1.0]}
    )
    assert LiftPins.of(per_leg).split == (True, False, True)
    assert (
        LiftPins.of(
            motors.replace({"objective.energy": "electrical", "actuators.regeneration": 0.6})
        )
        == NONE
    )


def test_settle_keeps_the_power_and_lifts_j(proto):
    pl = Planner(proto, "simplified")
    nlp, b = pl.nlp, pl.nlp.blocks
    x = nlp.pack(proto.initial_control_points_rad, proto.trajectory.initial_time, margin=0.01)
    power = x[b.slice("pp")] - x[b.slice("pm")]
    jerk = float(x[b.slice("J")][0])
    pinned = LiftPins(jerk=True, split=(True, False, True))
    lam = np.ones(b.size)
    pinned.settle(b, x, jerk, lam)
    assert x[b.slice("pp")] - x[b.slice("pm")] == pytest.approx(power, abs=1e-15)
    pm = x[b.slice("pm")].reshape(3, -1)
    assert np.all(pm[[0, 2]] == 0.0) and np.all(pm[1] > 0.0)
    assert x[b.slice("J")][0] == 0.0 and lam[b.slice("J")][0] == 0.0
    assert np.all(lam[b.slice("pp")].reshape(3, -1)[[0, 2]] == 0.0)
    NONE.settle(b, x, jerk)  # back to unpinned: a feasible split, J at the plan's jerk
    assert x[b.slice("pp")] - x[b.slice("pm")] == pytest.approx(power, abs=1e-15)
    assert np.all(x[b.slice("pp")] >= 0.0) and np.all(x[b.slice("pm")] >= 0.0)
    assert x[b.slice("J")][0] == jerk


def _solve_unpinned(monkeypatch, problem, model, **kw):
    with monkeypatch.context() as m:
        m.setattr(ipopt_module.LiftPins, "of", classmethod(lambda cls, *a, **k: NONE))
        return Planner(problem, model, **kw).solve(problem)


def test_zero_jerk_weight_pins_j_and_keeps_the_optimum(proto, monkeypatch):
    # a case where both paths end at the same local optimum (they need not: the simplified
    # model at (0.6, 0.4, 0) has two, 0.76781 pinned and 0.76679 unpinned)
    p = proto.replace({"objective.weights": [0.5, 0.5, 0.0]})
    pl = Planner(p, "complete")
    sol = pl.solve(p)
    assert sol.ok and sol.solver.passes[0].return_status == "Solve_Succeeded"
    assert sol.kkt.x[pl.nlp.blocks.slice("J")][0] == 0.0  # was 1e5: the barrier's drift
    assert sol.optimal.J > 0.0  # the plan's jerk, as reported
    # the NLP's f is the plan's f: to IPOPT's bound relaxation (1e-8), as without pins (3e-8)
    assert sol.solver.objective_nlp == pytest.approx(sol.optimal.f, rel=1e-7)
    free = _solve_unpinned(monkeypatch, p, "complete")
    assert free.ok and sol.optimal.f == pytest.approx(free.optimal.f, rel=1e-8)
    assert sol.solver.iterations < free.solver.iterations
    # the freed jerk rows left IPOPT's problem (kept as (-inf, inf) rows they cost iterations)
    jerk_rows = pl.nlp.groups.slice("jerk").stop - pl.nlp.groups.slice("jerk").start
    sizes = {solver.size1_in("lbg") for _, solver in pl._solvers.values()}
    assert int(pl._rows.sum()) - jerk_rows in sizes


def test_ideal_regeneration_pins_the_split_and_keeps_the_optimum(motors, monkeypatch):
    p = _ideal_regeneration(motors)
    pl = Planner(p, "complete")
    sol = pl.solve(p)
    assert sol.ok and sol.solver.fallback_from is None and len(sol.solver.passes) == 1
    assert sol.solver.iterations < 40  # 150 + 21 (exact) before
    b = pl.nlp.blocks
    assert np.all(sol.kkt.x[b.slice("pm")] == 0.0)
    power = np.array(pl.nlp.funcs["lifted"](sol.kkt.x, sol.kkt.p)[1]).ravel()
    assert sol.kkt.x[b.slice("pp")] == pytest.approx(
        power, abs=1e-9
    )  # pp = p: the exact signed split
    assert sol.solver.objective_nlp == pytest.approx(sol.optimal.f, rel=1e-7)
    free = _solve_unpinned(monkeypatch, p, "complete", hessian="exact")
    # the same optimum; the unpinned one stops 1e-8 above it, its split never quite exact
    assert free.ok and sol.optimal.f == pytest.approx(free.optimal.f, rel=1e-7)
    assert sol.optimal.f <= free.optimal.f


def test_sensitivities_at_a_pinned_point_see_the_plans_lifts(proto):
    """df*/dK3 at K3 = 0 is J*/J0 (the envelope theorem, from the right): the pinned J = 0
    must not leak into dL/dp.
    """
    from capaman_nlp.studies.sensitivities import sensitivity

    p = proto.replace({"objective.weights": [0.6, 0.4, 0.0]})
    sol, sens = sensitivity(
        p,
        "simplified",
        keys=["objective.weights.2", "objective.weights.0"],
        start="initial",
        metrics=False,
    )
    ref = sol.problem.objective.reference  # held fixed by sensitivity()
    E0, J0 = ref["energy"], ref["jerk"]
    d = {s.key: s.df_dp for s in sens}
    assert d["objective.weights.2"] == pytest.approx(sol.optimal.J / J0, rel=1e-6)
    assert d["objective.weights.0"] == pytest.approx(sol.optimal.E / E0, rel=1e-6)


def test_regeneration_sensitivity_at_eta_one_matches_a_re_solve(motors):
    """df*/d eta_1 at eta = 1 (pm pinned at 0) against the one-sided difference of re-solves,
    on the lowering move (the legs brake, so eta matters).
    """
    from capaman_nlp.studies.sensitivities import sensitivity

    lowering = _ideal_regeneration(motors).replace(
        {"trajectory.start_deg": [85.0, 75.0, 95.0], "trajectory.end_deg": [70.0, 60.0, 85.0]}
    )
    sol, sens = sensitivity(
        lowering, "complete", keys=["actuators.regeneration.0"], start="initial", metrics=False
    )
    lower = sol.problem.replace({"actuators.regeneration": [0.99, 1.0, 1.0]})
    f_lower = Planner(lower, "complete").solve(lower).optimal.f
    slope = (sol.optimal.f - f_lower) / 0.01
    assert slope < 0.0  # returning more braking energy lowers f*
    assert sens[0].df_dp == pytest.approx(slope, rel=0.02)
