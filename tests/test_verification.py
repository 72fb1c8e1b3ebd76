"""The fine-grid verification, pinned with limits just either side of the plan's own
extremes: a looser tolerance or a dropped check fails a test (benchmarks/mutation.py
plants such bugs).
"""

from __future__ import annotations

import numpy as np
import pytest

from capaman_nlp import solve
from capaman_nlp.model.sampling import energy, fine_grid, max_jerk, sample
from capaman_nlp.planning.verify import LIMIT_REL, TOL, verify

INSIDE = 1e-4  # a limit this much (relative) inside the plan's own extreme
OUTSIDE = 1e-3  # ... and this much outside it
JUST = 1e-9  # relative step past a validation edge


# ----------------------------------------------------------------- fine-grid verification


@pytest.fixture(scope="module")
def plan(proto):
    """The prototype's optimum from the initial trajectory (torque limits +-5 N m)."""
    sol = solve(proto, "complete", start="initial")
    assert sol.ok and proto.limits.torque == ((-5.0, 5.0),) * 3
    return sol


def _verify(sol, problem, control_points=None):
    """Verify the plan (or other control points with its travel time) against ``problem``."""
    cp = sol.control_points if control_points is None else control_points
    e_quad = (
        sol.verification.energy_quadrature_J
        if control_points is None
        else energy(problem, sol.model, cp, sol.travel_time, problem.objective.energy)
    )
    return verify(problem, sol.model, cp, sol.travel_time, e_quad)


def test_the_plan_passes_its_own_problem(plan, proto):
    v = _verify(plan, proto)
    assert v.violated == [] and v.torque_Nm == 0.0 and v.stroke_m == 0.0 and v.time_s == 0.0
    assert v.grid_points == len(plan.sample().t)


def test_torque_limit_just_inside_the_plan_is_flagged(plan, proto):
    """Margins 1e-4 and 1e-5 of max|tau| are 100x and 10x the tolerance (1e-6 of the
    bound): a 10x looser tolerance already misses the second one.
    """
    peak = float(np.abs(plan.sample().tau).max())
    assert 0.5 < peak < 1.0  # leg 2's, far below the 5 N m limit
    for margin in (INSIDE, 1e-5):
        lim = peak * (1 - margin)
        v = _verify(plan, proto.replace({"limits.torque": [[-lim, lim]] * 3}))
        assert v.violated == ["torque"], margin
        assert v.torque_Nm == pytest.approx(peak * margin, rel=1e-6)
        assert v.worst["torque_Nm"][1] == pytest.approx(peak * margin, rel=1e-6)
    # within the tolerance: excess 0.5e-6 of the limit is not a violation
    lim = peak * (1 - 0.5 * LIMIT_REL)
    v = _verify(plan, proto.replace({"limits.torque": [[-lim, lim]] * 3}))
    assert v.violated == [] and v.torque_Nm == pytest.approx(0.5e-6 * peak, rel=1e-6)


def test_torque_limit_just_outside_the_plan_passes(plan, proto):
    peak = float(np.abs(plan.sample().tau).max())
    lim = peak * (1 + OUTSIDE)
    v = _verify(plan, proto.replace({"limits.torque": [[-lim, lim]] * 3}))
    assert v.violated == [] and v.torque_Nm == 0.0


def test_torque_limit_of_one_leg_on_the_negative_side(plan, proto):
    S = plan.sample()
    low = float(S.tau[2].min())  # leg 3 pulls down to -0.19 N m
    assert low < -0.1
    tq = [[-1.0, 1.0], [-1.0, 1.0], [low * (1 - INSIDE), 1.0]]
    v = _verify(plan, proto.replace({"limits.torque": tq}))
    assert v.violated == ["torque"] and v.worst["torque_Nm"] == pytest.approx(
        [0.0, 0.0, -low * INSIDE], abs=1e-12
    )
    tq[2][0] = low * (1 + OUTSIDE)
    assert _verify(plan, proto.replace({"limits.torque": tq})).violated == []


def test_stroke_just_inside_the_plan_is_flagged(plan, proto):
    S = plan.sample()
    s_min, s_max = float(S.s.min()), float(S.s.max())
    assert s_min < -0.02 and 0.008 < s_max < 0.01  # leg 1 at the start; leg 2 mid-way
    # margins of 22x and 89x the tolerance (1e-7 m)
    for stroke, excess in (
        ([s_min * (1 - INSIDE), 0.05], -s_min * INSIDE),
        ([-0.05, s_max * (1 - 10 * INSIDE)], s_max * 10 * INSIDE),
    ):
        v = _verify(plan, proto.replace({"geometry.stroke": stroke}))
        assert v.violated == ["stroke"], stroke
        assert v.stroke_m == pytest.approx(excess, rel=1e-6) and excess > 10 * TOL["stroke"]
    v = _verify(
        plan, proto.replace({"geometry.stroke": [s_min * (1 + OUTSIDE), s_max * (1 + OUTSIDE)]})
    )
    assert v.violated == [] and v.stroke_m == 0.0


def _overshooting(plan):
    """The plan with leg 1's first and last free control points pushed out, so that its
    crank angle leaves [start, end] = [70, 85] deg between the end points.
    """
    cp = plan.control_points.copy()
    m = plan.problem.trajectory.fixed_ends
    cp[0, m] = np.radians(66.0)
    cp[0, -m - 1] = np.radians(88.0)
    return cp


def test_crank_angle_just_inside_the_plan_is_flagged(plan, proto):
    cp = _overshooting(plan)
    a = sample(proto, plan.model, cp, plan.travel_time, fine_grid(plan.travel_time)).alpha[0]
    lo, hi = np.degrees(a.min()), np.degrees(a.max())
    assert 60 < lo < 69.5 and 85.5 < hi < 90  # inside the box, outside the end points
    assert _verify(plan, proto, cp).violated == []
    for box, excess in (
        ([lo * (1 + INSIDE), 90.0], np.radians(lo * INSIDE)),
        ([60.0, hi * (1 - INSIDE)], np.radians(hi * INSIDE)),
    ):
        v = _verify(plan, proto.replace({"limits.alpha_deg.0": box}), cp)
        assert v.violated == ["alpha"], box
        assert v.alpha_rad == pytest.approx(excess, rel=1e-6)
        assert v.worst["alpha_rad"][1:] == [0.0, 0.0]
    v = _verify(
        plan, proto.replace({"limits.alpha_deg.0": [lo * (1 - OUTSIDE), hi * (1 + OUTSIDE)]}), cp
    )
    assert v.violated == [] and v.alpha_rad == 0.0


def test_travel_time_just_outside_its_limits_is_flagged(plan, proto):
    Tt = plan.travel_time
    assert 0.2 < Tt < 0.4
    for lo, hi, excess in (
        (0.1, Tt * (1 - INSIDE), Tt * INSIDE),
        (Tt * (1 + INSIDE), 0.5, Tt * INSIDE),
        (0.1, Tt * (1 + OUTSIDE), 0.0),
        (Tt * (1 - OUTSIDE), 0.5, 0.0),
    ):
        # T0 (the normaliser of Tt, not a limit) kept inside, as a problem file must
        v = _verify(
            plan, proto.replace({"limits.time": [lo, hi], "trajectory.initial_time": (lo + hi) / 2})
        )
        assert v.violated == (["time"] if excess else []), (lo, hi)
        assert v.time_s == pytest.approx(excess, rel=1e-6, abs=0.0)


@pytest.mark.parametrize(
    "kind,name",
    [("velocity", "velocity"), ("acceleration", "acceleration"), ("jerk", "jerk_limit")],
)
def test_kinematic_limit_just_inside_the_plan_is_flagged(plan, proto, kind, name):
    """Crank rates and accelerations on the grid and jerks per span (exact for cubics)
    against one limit for all legs: 1e-4 and 1e-5 inside are 100x and 10x the tolerance
    (1e-6 of the largest limit); 1e-3 outside passes.
    """
    S = plan.sample()
    peak = float(
        np.abs({"velocity": S.dalpha, "acceleration": S.ddalpha, "jerk": S.jerk}[kind]).max()
    )
    assert peak > 0.5
    attr = {
        "velocity": "velocity_rad_s",
        "acceleration": "acceleration_rad_s2",
        "jerk": "jerk_limit_rad_s3",
    }[kind]
    assert getattr(_verify(plan, proto), attr) == 0.0
    for margin in (INSIDE, 1e-5):
        v = _verify(plan, proto.replace({f"limits.{kind}": peak * (1 - margin)}))
        assert v.violated == [name], margin
        assert getattr(v, attr) == pytest.approx(peak * margin, rel=1e-5)
    v = _verify(plan, proto.replace({f"limits.{kind}": [peak * (1 + OUTSIDE)] * 3}))
    assert v.violated == [] and getattr(v, attr) == 0.0


def test_an_acceleration_step_at_the_ends_is_flagged_for_smooth_ends(plan, proto):
    """Smooth ends fix three control points at each end (v = a = 0); moving the third
    one leaves v = 0 but steps the acceleration: flagged, unless the problem asks for
    the paper's v = 0 ends only.
    """
    m = proto.trajectory.fixed_ends
    assert (proto.trajectory.boundary, m) == ("acceleration", 3)
    assert max(_verify(plan, proto).end_steps["acceleration"]) <= TOL["rest"]
    for k in (m - 1, -m):
        cp = plan.control_points.copy()
        cp[1, k] += np.radians(0.5)
        v = _verify(plan, proto, cp)
        assert v.violated == ["smooth_ends"], k
        assert max(v.end_steps["acceleration"]) > 1.0  # rad/s^2, a real step
        paper_ends = proto.replace({"trajectory.boundary": "velocity"})
        assert _verify(plan, paper_ends, cp).violated == []


def test_reported_f_is_the_weighted_sum_of_its_terms_and_ipopts_own(plan, proto):
    """The reported f = K1 E/E0 + K2 Tt/T0 + K3 J/J0 with the reported E, Tt, J (J = max
    |jerk| of either sign, recomputed from the control points), and IPOPT's own objective
    equals it at the optimum: there the jerk epigraph J and the power split are tight. A
    one-sided epigraph (J >= max jerk only) leaves IPOPT's f below the reported one.
    """
    K, i, o = proto.objective.weights, plan.initial, plan.optimal
    assert i.f == 1.0 and i.Tt == proto.trajectory.initial_time
    assert o.J == pytest.approx(max_jerk(plan.control_points, plan.travel_time), rel=1e-12)
    assert o.J == pytest.approx(plan.verification.jerk_fine_grid_rad_s3, rel=1e-9)
    assert o.f == pytest.approx(K[0] * o.E / i.E + K[1] * o.Tt / i.Tt + K[2] * o.J / i.J, rel=1e-6)
    assert plan.solver.objective_nlp == pytest.approx(o.f, rel=1e-6)


def test_a_binding_stroke_limit_holds_on_the_fine_grid(plan, proto):
    """Leg 2's stroke peaks mid-way (about 9 mm), above every end pose's (8.7 mm at
    most): a limit between them binds, and the plan must honour it between the nodes too.
    """
    S = plan.sample()
    ends = max(float(S.s[:, 0].max()), float(S.s[:, -1].max()))
    hi = 0.5 * (ends + float(S.s.max()))
    sol = solve(proto.replace({"geometry.stroke": [-0.05, hi]}), "complete", start="initial")
    assert sol.ok and sol.status == "optimal", (sol.status, sol.verification.violated)
    assert float(sol.sample().s.max()) <= hi + TOL["stroke"]
    assert any(c.name == "geometry.stroke.1" for c in sol.active_constraints)
    assert sol.optimal.f > plan.optimal.f  # a binding limit costs something
