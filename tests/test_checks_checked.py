"""Checks that are themselves checked: every limit of the fine-grid verification, every
validation of a problem and the GA's elitism are pinned with values just either side
of their edge, so a looser tolerance, a dropped check or a disabled rule fails a test
(``benchmarks/mutation.py`` applies such one-line bugs and runs the suite).
"""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from conftest import base_dict, del_key, set_key

from capaman_nlp import ProblemError, UnreachablePoseError, load_problem, problem_from_dict, solve
from capaman_nlp.model.sampling import energy, fine_grid, max_jerk, sample
from capaman_nlp.planning.ga import GASettings, GeneticAlgorithm, _better_than
from capaman_nlp.planning.verify import LIMIT_REL, TOL, verify
from capaman_nlp.problem.sections import (
    MAX_CONTROL_POINTS,
    MAX_DEGREE,
    MAX_GRAVITY,
    MAX_LENGTH,
    MAX_MASS,
    MAX_NODES_PER_SPAN,
    MAX_TIME,
    MIN_LENGTH,
    MIN_MASS,
    MIN_TIME,
)

INSIDE = 1e-4       # a limit this much (relative) inside the plan's own extreme
OUTSIDE = 1e-3      # ... and this much outside it
JUST = 1e-9         # relative step past a validation edge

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
    e_quad = (sol.verification.energy_quadrature_J if control_points is None
              else energy(problem, sol.model, cp, sol.travel_time, problem.objective.energy))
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
    assert 0.5 < peak < 1.0                                 # leg 2's, far below the 5 N m limit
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
    low = float(S.tau[2].min())                              # leg 3 pulls down to -0.19 N m
    assert low < -0.1
    tq = [[-1.0, 1.0], [-1.0, 1.0], [low * (1 - INSIDE), 1.0]]
    v = _verify(plan, proto.replace({"limits.torque": tq}))
    assert v.violated == ["torque"] and v.worst["torque_Nm"] == pytest.approx([0.0, 0.0, -low * INSIDE], abs=1e-12)
    tq[2][0] = low * (1 + OUTSIDE)
    assert _verify(plan, proto.replace({"limits.torque": tq})).violated == []


def test_stroke_just_inside_the_plan_is_flagged(plan, proto):
    S = plan.sample()
    s_min, s_max = float(S.s.min()), float(S.s.max())
    assert s_min < -0.02 and 0.008 < s_max < 0.01            # leg 1 at the start; leg 2 mid-way
    # margins of 22x and 89x the tolerance (1e-7 m)
    for stroke, excess in (([s_min * (1 - INSIDE), 0.05], -s_min * INSIDE),
                           ([-0.05, s_max * (1 - 10 * INSIDE)], s_max * 10 * INSIDE)):
        v = _verify(plan, proto.replace({"geometry.stroke": stroke}))
        assert v.violated == ["stroke"], stroke
        assert v.stroke_m == pytest.approx(excess, rel=1e-6) and excess > 10 * TOL["stroke"]
    v = _verify(plan, proto.replace({"geometry.stroke": [s_min * (1 + OUTSIDE), s_max * (1 + OUTSIDE)]}))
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
    assert 60 < lo < 69.5 and 85.5 < hi < 90                  # inside the box, outside the end points
    assert _verify(plan, proto, cp).violated == []
    for box, excess in (([lo * (1 + INSIDE), 90.0], np.radians(lo * INSIDE)),
                        ([60.0, hi * (1 - INSIDE)], np.radians(hi * INSIDE))):
        v = _verify(plan, proto.replace({"limits.alpha_deg.0": box}), cp)
        assert v.violated == ["alpha"], box
        assert v.alpha_rad == pytest.approx(excess, rel=1e-6)
        assert v.worst["alpha_rad"][1:] == [0.0, 0.0]
    v = _verify(plan, proto.replace({"limits.alpha_deg.0": [lo * (1 - OUTSIDE), hi * (1 + OUTSIDE)]}), cp)
    assert v.violated == [] and v.alpha_rad == 0.0


def test_travel_time_just_outside_its_limits_is_flagged(plan, proto):
    Tt = plan.travel_time
    assert 0.2 < Tt < 0.4
    for lo, hi, excess in ((0.1, Tt * (1 - INSIDE), Tt * INSIDE), (Tt * (1 + INSIDE), 0.5, Tt * INSIDE),
                           (0.1, Tt * (1 + OUTSIDE), 0.0), (Tt * (1 - OUTSIDE), 0.5, 0.0)):
        # T0 (the normaliser of Tt, not a limit) kept inside, as a problem file must
        v = _verify(plan, proto.replace({"limits.time": [lo, hi], "trajectory.initial_time": (lo + hi) / 2}))
        assert v.violated == (["time"] if excess else []), (lo, hi)
        assert v.time_s == pytest.approx(excess, rel=1e-6, abs=0.0)


@pytest.mark.parametrize("kind,name", [("velocity", "velocity"), ("acceleration", "acceleration"),
                                       ("jerk", "jerk_limit")])
def test_kinematic_limit_just_inside_the_plan_is_flagged(plan, proto, kind, name):
    """Crank rates and accelerations on the grid and jerks per span (exact for cubics)
    against one limit for all legs: 1e-4 and 1e-5 inside are 100x and 10x the tolerance
    (1e-6 of the largest limit); 1e-3 outside passes.
    """
    S = plan.sample()
    peak = float(np.abs({"velocity": S.dalpha, "acceleration": S.ddalpha, "jerk": S.jerk}[kind]).max())
    assert peak > 0.5
    attr = {"velocity": "velocity_rad_s", "acceleration": "acceleration_rad_s2", "jerk": "jerk_limit_rad_s3"}[kind]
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
        assert max(v.end_steps["acceleration"]) > 1.0               # rad/s^2, a real step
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
    assert sol.optimal.f > plan.optimal.f          # a binding limit costs something


# ------------------------------------------------------------------------ problem checks


def _with(changes: dict) -> dict:
    """A valid problem dict (conftest.base_dict) with dotted keys set (dicts made as needed)."""
    d = copy.deepcopy(base_dict())
    for dotted, value in changes.items():
        set_key(d, dotted, value, create=True)
    return d


def _without(*dotted: str) -> dict:
    d = copy.deepcopy(base_dict())
    for k in dotted:
        del_key(d, k)
    return d


def _rows(m: int, changes: dict | None = None) -> list[list[float]]:
    """Valid initial control points (n = 8) of base_dict with start and end each ``m``
    times, then ``changes`` {(leg, index): value} applied.
    """
    start, end = base_dict()["trajectory"]["start_deg"], base_dict()["trajectory"]["end_deg"]
    rows = [[float(a)] * m + np.linspace(a, b, 10 - 2 * m)[1:-1].tolist() + [float(b)] * m for a, b in zip(start, end)]
    for (leg, k), v in (changes or {}).items():
        rows[leg][k] = v
    return rows


LENGTHS = ("a", "b", "h", "r_p", "r_b")
BODIES = ("platform", "crank", "coupler", "bar")

INVALID = [  # (changes, key the error must name)
    # top level and sections: unknown keys, wrong kinds
    ({"colour": "red"}, "colour"),
    ({"geometry.c": 0.2}, "geometry.c"),
    ({"masses.payloads": 1.0}, "masses.payloads"),
    ({"trajectory.knots": [0, 1]}, "trajectory.knots"),
    ({"limits.speed": [0, 1]}, "limits.speed"),
    ({"objective.mode": "fast"}, "objective.mode"),
    ({"transcription.nodes": 5}, "transcription.nodes"),
    ({"geometry": [1, 2]}, "geometry"),
    ({"transcription": 5}, "transcription"),
    # name: a plain file name
    ({"name": ""}, "name"), ({"name": "  "}, "name"), ({"name": ".hidden"}, "name"), ({"name": ".."}, "name"),
    ({"name": "a/b"}, "name"), ({"name": "a\\b"}, "name"), ({"name": "a\0b"}, "name"), ({"name": " t"}, "name"),
    ({"name": "t "}, "name"), ({"name": "x" * 201}, "name"), ({"name": 5}, "name"),
    # geometry: lengths within [MIN_LENGTH, MAX_LENGTH], numbers only; stroke a pair lo < hi
    *[({f"geometry.{k}": 0.0}, f"geometry.{k}") for k in LENGTHS],
    *[({f"geometry.{k}": -MIN_LENGTH}, f"geometry.{k}") for k in LENGTHS],
    *[({f"geometry.{k}": MIN_LENGTH * (1 - JUST)}, f"geometry.{k}") for k in LENGTHS],
    *[({f"geometry.{k}": MAX_LENGTH * (1 + JUST)}, f"geometry.{k}") for k in LENGTHS],
    ({"geometry.b": "80 mm"}, "geometry.b"), ({"geometry.b": True}, "geometry.b"), ({"geometry.b": None}, "geometry.b"),
    ({"geometry.b": float("nan")}, "geometry.b"), ({"geometry.h": float("inf")}, "geometry.h"),
    ({"geometry.stroke": [0.05, 0.05]}, "geometry.stroke"),
    ({"geometry.stroke": [0.05, -0.05]}, "geometry.stroke"),
    ({"geometry.stroke": [-0.05]}, "geometry.stroke"),
    ({"geometry.stroke": 0.05}, "geometry.stroke"),
    ({"geometry.stroke": [-MAX_LENGTH * (1 + JUST), 0.05]}, "geometry.stroke.0"),
    ({"geometry.stroke": [-0.05, MAX_LENGTH * (1 + JUST)]}, "geometry.stroke.1"),
    ({"geometry.stroke": [-0.05, "5 cm"]}, "geometry.stroke.1"),
    # masses: bodies > 0 within [MIN_MASS, MAX_MASS]; payload >= 0 up to MAX_MASS
    *[({f"masses.{k}": 0.0}, f"masses.{k}") for k in BODIES],
    *[({f"masses.{k}": MIN_MASS * (1 - JUST)}, f"masses.{k}") for k in BODIES],
    *[({f"masses.{k}": MAX_MASS * (1 + JUST)}, f"masses.{k}") for k in BODIES],
    ({"masses.payload": -1e-9}, "masses.payload"),
    ({"masses.payload": -1.0}, "masses.payload"),
    ({"masses.payload": MAX_MASS * (1 + JUST)}, "masses.payload"),
    ({"masses.payload": "1 kg"}, "masses.payload"),
    # trajectory: degree 3..MAX_DEGREE, control points max(4, degree + 1)..MAX_CONTROL_POINTS
    ({"trajectory.degree": 2}, "trajectory.degree"),
    ({"trajectory.degree": MAX_DEGREE + 1}, "trajectory.degree"),
    ({"trajectory.degree": 3.0}, "trajectory.degree"),
    ({"trajectory.degree": True}, "trajectory.degree"),
    # control points: at least one free one (2 x 3 fixed, or 2 x 2 with v = 0 ends) and degree + 1
    ({"trajectory.control_points": 6}, "trajectory.control_points"),
    ({"trajectory.control_points": 4, "trajectory.boundary": "velocity"}, "trajectory.control_points"),
    ({"trajectory.degree": 5, "trajectory.control_points": 5, "trajectory.boundary": "velocity"},
     "trajectory.control_points"),
    ({"trajectory.degree": 7, "trajectory.control_points": 7}, "trajectory.control_points"),
    ({"trajectory.degree": MAX_DEGREE, "trajectory.control_points": MAX_DEGREE, "trajectory.boundary": "velocity"},
     "trajectory.control_points"),
    ({"trajectory.control_points": MAX_CONTROL_POINTS + 1}, "trajectory.control_points"),
    ({"trajectory.control_points": 7.5}, "trajectory.control_points"),
    ({"trajectory.start_deg": [70, 60]}, "trajectory.start_deg"),
    ({"trajectory.end_deg": [85, 75, 95, 0]}, "trajectory.end_deg"),
    ({"trajectory.start_deg.1": "60"}, "trajectory.start_deg.1"),
    ({"trajectory.end_deg.2": float("nan")}, "trajectory.end_deg.2"),
    ({"trajectory.initial_time": 0.0}, "trajectory.initial_time"),
    ({"trajectory.initial_time": MIN_TIME * (1 - JUST)}, "trajectory.initial_time"),
    ({"trajectory.initial_time": MAX_TIME * (1 + JUST)}, "trajectory.initial_time"),
    # start and end inside the crank-angle box (either side, to the degree's billionth)
    ({"limits.alpha_deg.0": [70 * (1 + JUST), 90]}, "trajectory.start_deg.0"),
    ({"limits.alpha_deg.1": [50, 60 * (1 - JUST)]}, "trajectory.start_deg.1"),
    ({"limits.alpha_deg.0": [60, 85 * (1 - JUST)]}, "trajectory.end_deg.0"),
    ({"limits.alpha_deg.2": [80, 95 * (1 - JUST)]}, "trajectory.end_deg.2"),
    # initial control points: 3 rows of n, start and end repeated as the boundary fixes them
    # (3 times for smooth ends, 2 for the paper's v = 0 ends), inside the box
    ({"trajectory.initial_control_points_deg": _rows(3)[:2]}, "trajectory.initial_control_points_deg"),
    ({"trajectory.initial_control_points_deg": "linear"}, "trajectory.initial_control_points_deg"),
    ({"trajectory.initial_control_points_deg": [_rows(3)[0][:-1], *_rows(3)[1:]]},
     "trajectory.initial_control_points_deg.0"),
    ({"trajectory.initial_control_points_deg": _rows(3, {(0, 2): 70.5})}, "trajectory.initial_control_points_deg.0"),
    ({"trajectory.initial_control_points_deg": _rows(3, {(1, -3): 74.5})}, "trajectory.initial_control_points_deg.1"),
    ({"trajectory.initial_control_points_deg": _rows(3, {(2, 0): 85.5})}, "trajectory.initial_control_points_deg.2"),
    ({"trajectory.initial_control_points_deg": _rows(2, {(0, 1): 70.5}), "trajectory.boundary": "velocity"},
     "trajectory.initial_control_points_deg.0"),
    ({"trajectory.initial_control_points_deg": _rows(2, {(2, -2): 94.5}), "trajectory.boundary": "velocity"},
     "trajectory.initial_control_points_deg.2"),
    ({"trajectory.initial_control_points_deg": _rows(3, {(2, 4): 100 * (1 + JUST)})},
     "trajectory.initial_control_points_deg.2"),
    ({"trajectory.initial_control_points_deg": _rows(3, {(0, 3): 60 * (1 - JUST)})},
     "trajectory.initial_control_points_deg.0"),
    ({"trajectory.boundary": "jerk"}, "trajectory.boundary"),
    ({"trajectory.boundary": None}, "trajectory.boundary"),
    # limits: three pairs lo < hi; time > 0 within [MIN_TIME, MAX_TIME]; torque pairs lo < hi
    ({"limits.alpha_deg": [[60, 90], [50, 120]]}, "limits.alpha_deg"),
    ({"limits.alpha_deg": "60..90"}, "limits.alpha_deg"),
    ({"limits.alpha_deg.1": [120, 50]}, "limits.alpha_deg.1"),
    ({"limits.alpha_deg.1": [75, 75]}, "limits.alpha_deg.1"),
    ({"limits.alpha_deg.2": [80]}, "limits.alpha_deg.2"),
    ({"limits.alpha_deg.0": [60, "90"]}, "limits.alpha_deg.0.1"),
    ({"limits.time": [0.3, 0.3]}, "limits.time"),
    ({"limits.time": [0.5, 0.1]}, "limits.time"),
    ({"limits.time": [0.1, 0.3, 0.5]}, "limits.time"),
    ({"limits.time": [[0.1, 0.5]]}, "limits.time"),
    ({"limits.time": [[0.1], 0.5]}, "limits.time.0"),
    ({"limits.time": [0.0, 0.5]}, "limits.time.0"),
    ({"limits.time": [-0.1, 0.5]}, "limits.time.0"),
    ({"limits.time": [MIN_TIME * (1 - JUST), 0.5]}, "limits.time.0"),
    ({"limits.time": [0.1, MAX_TIME * (1 + JUST)]}, "limits.time.1"),
    ({"limits.torque": [5, -5]}, "limits.torque.0"),
    ({"limits.torque": [2, 2]}, "limits.torque.0"),
    ({"limits.torque": [[-1, 1], [1, -1], [-1, 1]]}, "limits.torque.1"),
    ({"limits.torque": [[-1, 1], [-1, 1], [1, 1]]}, "limits.torque.2"),
    ({"limits.torque": [[-1, 1], [-1, 1]]}, "limits.torque"),
    ({"limits.torque": 5.0}, "limits.torque"),
    ({"limits.torque": [-5, float("-inf")]}, "limits.torque.0.1"),      # +inf (or null) is an open side
    ({"limits.torque": [float("inf"), 5]}, "limits.torque.0.0"),
    # kinematic limits: one magnitude > 0 for all legs, or three
    *[({f"limits.{k}": v}, f"limits.{k}{sub}") for k in ("velocity", "acceleration", "jerk")
      for v, sub in ((0.0, ""), (-1e-9, ""), ([1.0, 2.0], ""), ([1.0, 0.0, 1.0], ".1"), ("fast", ""),
                     (True, ""), (float("-inf"), ""), (float("nan"), ""))],
    # objective: three weights >= 0, not all zero; a known energy mode
    ({"objective.weights": [0, 0, 0]}, "objective.weights"),
    ({"objective.weights": [0.5, -1e-9, 0.6]}, "objective.weights.1"),
    ({"objective.weights": [-1e-9, 0, 0]}, "objective.weights.0"),
    ({"objective.weights": [1, 0]}, "objective.weights"),
    ({"objective.weights": [1, 0, True]}, "objective.weights.2"),
    ({"objective.energy": "kinetic"}, "objective.energy"),
    ({"objective.energy": None}, "objective.energy"),
    # fixed references E0 [J] and J0 [rad/s^3]: a mapping of either, each > 0
    ({"objective.reference": {}}, "objective.reference"),
    ({"objective.reference": {"power": 1.0}}, "objective.reference"),
    ({"objective.reference": [1.0, 2.0]}, "objective.reference"),
    ({"objective.reference": {"energy": 0.0}}, "objective.reference.energy"),
    ({"objective.reference": {"energy": 1.0, "jerk": -1e-9}}, "objective.reference.jerk"),
    ({"objective.reference": {"jerk": 1e-6 * (1 - JUST)}}, "objective.reference.jerk"),
    ({"objective.reference": {"energy": 1e-9 * (1 - JUST)}}, "objective.reference.energy"),
    # platform inertia: three moments > 0, each triangle inequality, at most MAX_MASS MAX_LENGTH^2
    ({"platform_inertia": [1.0, 1.0, 2.0 * (1 + JUST)]}, "platform_inertia"),
    ({"platform_inertia": [2.0 * (1 + JUST), 1.0, 1.0]}, "platform_inertia"),
    ({"platform_inertia": [1.0, 2.0 * (1 + JUST), 1.0]}, "platform_inertia"),
    ({"platform_inertia": [1.0, 0.0, 1.0]}, "platform_inertia.1"),
    ({"platform_inertia": [1.0, 1.0, -1.0]}, "platform_inertia.2"),
    ({"platform_inertia": [1.0, 1.0]}, "platform_inertia"),
    ({"platform_inertia": [MAX_MASS * MAX_LENGTH ** 2 * (1 + JUST)] * 3}, "platform_inertia.0"),
    # gravity >= 0, at most MAX_GRAVITY
    ({"gravity": -1e-9}, "gravity"),
    ({"gravity": MAX_GRAVITY * (1 + JUST)}, "gravity"),
    ({"gravity": "9.81"}, "gravity"),
    # transcription: 1..MAX_NODES_PER_SPAN nodes per span
    ({"transcription.nodes_per_span": 0}, "transcription.nodes_per_span"),
    ({"transcription.nodes_per_span": MAX_NODES_PER_SPAN + 1}, "transcription.nodes_per_span"),
    ({"transcription.nodes_per_span": 5.0}, "transcription.nodes_per_span"),
]

MISSING = ["name", "geometry", "masses", "trajectory", "limits", "objective",
           *[f"geometry.{k}" for k in (*LENGTHS, "stroke")], *[f"masses.{k}" for k in BODIES],
           "trajectory.control_points", "trajectory.start_deg", "trajectory.end_deg", "trajectory.initial_time",
           "limits.alpha_deg", "limits.time", "objective.weights"]

VALID = [  # just inside each edge of INVALID: (changes, check of the loaded problem)
    ({"masses.payload": 0.0}, lambda p: p.masses.payload == 0.0),
    ({"masses.payload": 1e-9}, lambda p: p.model_parameters[5] == 2.912 + 1e-9),
    ({"masses.payload": MAX_MASS}, lambda p: p.masses.payload == MAX_MASS),
    ({"gravity": 0.0}, lambda p: p.gravity == 0.0),
    ({"gravity": MAX_GRAVITY}, lambda p: p.gravity == MAX_GRAVITY),
    ({"objective.weights": [0, 0, 1e-9]}, lambda p: p.objective.weights == (0, 0, 1e-9)),
    ({"objective.weights": [1, 0, 0], "objective.energy": "positive"}, lambda p: p.objective.energy == "positive"),
    ({"trajectory.control_points": 7}, lambda p: p.initial_control_points_rad.shape == (3, 7)),
    ({"trajectory.control_points": 5, "trajectory.boundary": "velocity"},
     lambda p: p.initial_control_points_rad.shape == (3, 5) and p.trajectory.fixed_ends == 2),
    ({"trajectory.degree": 5, "trajectory.control_points": 6, "trajectory.boundary": "velocity"},
     lambda p: p.trajectory.degree == 5),
    ({"trajectory.initial_control_points_deg": _rows(3)}, lambda p: p.trajectory.fixed_ends == 3),
    ({"trajectory.initial_control_points_deg": _rows(2), "trajectory.boundary": "velocity"},
     lambda p: p.trajectory.initial_control_points_deg[0][2] != 70),
    ({"trajectory.degree": MAX_DEGREE, "trajectory.control_points": MAX_DEGREE + 1},
     lambda p: p.trajectory.control_points == MAX_DEGREE + 1),
    ({"trajectory.control_points": MAX_CONTROL_POINTS}, lambda p: p.trajectory.control_points == MAX_CONTROL_POINTS),
    ({"trajectory.initial_time": MAX_TIME, "limits.time": [0.1, MAX_TIME]}, lambda p: p.limits.time == (0.1, MAX_TIME)),
    ({"limits.time": [0.3, 0.3 * (1 + JUST)]}, lambda p: p.limits.time[0] < p.limits.time[1]),
    ({"limits.time": [MIN_TIME, 0.5]}, lambda p: p.limits.time[0] == MIN_TIME),
    ({"limits.alpha_deg.0": [70, 85]}, lambda p: p.limits.alpha_deg[0] == (70, 85)),   # the end points themselves
    ({"limits.torque": [-1e-9, 1e-9]}, lambda p: p.limits.torque == ((-1e-9, 1e-9),) * 3),
    ({"geometry.stroke": [-MAX_LENGTH, MAX_LENGTH]}, lambda p: p.geometry.stroke == (-MAX_LENGTH, MAX_LENGTH)),
    ({"platform_inertia": [1.0, 1.0, 2.0]}, lambda p: p.platform_inertia == (1.0, 1.0, 2.0)),
    ({"platform_inertia": [2.0, 1.0, 1.0]}, lambda p: p.platform_inertia == (2.0, 1.0, 1.0)),
    ({"platform_inertia": [1.0, 2.0, 1.0]}, lambda p: p.platform_inertia == (1.0, 2.0, 1.0)),
    ({"transcription.nodes_per_span": 1}, lambda p: p.transcription.nodes_per_span == 1),
    ({"transcription.nodes_per_span": MAX_NODES_PER_SPAN}, lambda p: p.transcription.nodes_per_span == MAX_NODES_PER_SPAN),
    ({"name": "x" * 200}, lambda p: len(p.name) == 200),
    ({"limits.velocity": 1e-9}, lambda p: p.limits.velocity == (1e-9,) * 3),
    ({"limits.jerk": [1.0, 2.0, 3.0]}, lambda p: p.limits.jerk == (1.0, 2.0, 3.0)),
    ({"objective.reference": {"jerk": 1e-6}}, lambda p: p.objective.reference == {"jerk": 1e-6}),
    ({"objective.reference": {"energy": 1e-9}}, lambda p: p.objective.reference == {"energy": 1e-9}),
]


def _label(changes: dict) -> str:
    return ",".join(f"{k}={v!r}"[:40] for k, v in changes.items())


@pytest.mark.parametrize("changes,key", INVALID, ids=[_label(c) for c, _ in INVALID])
def test_just_invalid_value_names_its_key(changes, key):
    d = _with(changes)
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert e.value.key == key, str(e.value)
    assert str(e.value).startswith(f"{key} = ")


@pytest.mark.parametrize("key", MISSING)
def test_missing_required_key_is_named(key):
    with pytest.raises(ProblemError) as e:
        problem_from_dict(_without(key))
    assert e.value.key == key and e.value.reason == "missing required key"


@pytest.mark.parametrize("changes,check", VALID, ids=[_label(c) for c, _ in VALID])
def test_value_on_the_edge_is_accepted(changes, check):
    assert check(problem_from_dict(_with(changes)))


def test_just_valid_lengths_and_masses_are_accepted():
    """The physical ranges' own edges load (the poses need the prototype's link ratios,
    so the edges are tried on one length or mass at a time where the pose allows).
    """
    p = problem_from_dict(_with({f"masses.{k}": MIN_MASS for k in BODIES}))
    assert (p.masses.platform, p.masses.crank, p.masses.coupler, p.masses.bar) == (MIN_MASS,) * 4
    scale = MIN_LENGTH / 0.08                               # the whole machine scaled down to b = MIN_LENGTH
    geo = {k: v * scale for k, v in base_dict()["geometry"].items() if k != "stroke"}
    geo["b"] = MIN_LENGTH
    small = problem_from_dict(_with({f"geometry.{k}": v for k, v in geo.items()}))
    assert small.geometry.b == MIN_LENGTH and min(small.geometry.a, small.geometry.h, small.geometry.r_p) > MIN_LENGTH


def test_data_that_is_not_a_mapping_is_rejected():
    for data in ([1, 2], "name: t", None):
        with pytest.raises(ProblemError) as e:
            problem_from_dict(data)
        assert e.value.key == "" and e.value.reason == "must be a mapping"


def test_unreachable_pose_is_a_problem_error_naming_the_pose():
    with pytest.raises(UnreachablePoseError) as e:
        problem_from_dict(_with({"geometry.r_p": 0.005}))
    assert isinstance(e.value, ProblemError) and e.value.key == "trajectory.start_deg"


@pytest.mark.parametrize("t0,ok", [(0.1, True), (0.5, True), (0.1 * (1 - JUST), False), (0.5 * (1 + JUST), False)])
def test_a_problem_file_needs_t0_within_limits_time(tmp_path, t0, ok):
    """The file rule (not the dataclasses': a study may move limits.time past T0)."""
    d = _with({"trajectory.initial_time": t0})
    assert problem_from_dict(d).trajectory.initial_time == t0
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(d))
    if ok:
        assert load_problem(path).trajectory.initial_time == t0
    else:
        with pytest.raises(ProblemError) as e:
            load_problem(path)
        assert e.value.key == "trajectory.initial_time" and e.value.value == t0


def test_replace_revalidates(proto):
    for key, value in (("masses.payload", -1e-9), ("gravity", -1e-9), ("geometry.b", 0.0),
                       ("trajectory.degree", 2), ("transcription.nodes_per_span", 0)):
        with pytest.raises(ProblemError) as e:
            proto.replace({key: value})
        assert e.value.key == key
    assert proto.replace({"masses.payload": 0.5}).model_parameters[5] == pytest.approx(2.912 + 0.5)


# ----------------------------------------------------------------------------- the GA


class Rastrigin:
    """f(z) = 10 d + sum(z^2 - 10 cos(2 pi z)) on [-5.12, 5.12]^d, unconstrained."""

    def __init__(self, d: int = 4) -> None:
        self.lower, self.upper = np.full(d, -5.12), np.full(d, 5.12)

    def evaluate(self, Z):
        return 10 * Z.shape[1] + np.sum(Z ** 2 - 10 * np.cos(2 * np.pi * Z), axis=1), np.zeros(len(Z))


class Pinhole:
    """f(z) = sum z, feasible only within 1e-9 of c (violation: the distance beyond that).

    Seeded with c, the GA keeps a feasible best only if elitism puts it back whenever
    selection or the operators lose it: nothing else is ever feasible.
    """

    c = np.array([0.3, -0.2, 0.1])

    def __init__(self) -> None:
        self.lower, self.upper = np.full(3, -1.0), np.full(3, 1.0)

    def evaluate(self, Z):
        return np.sum(Z, axis=1), np.maximum(np.abs(Z - self.c).max(axis=1) - 1e-9, 0.0)


SMALL = {"population": 40, "generations": 30}


def _rises(history):
    return sum(b > a for a, b in zip(history, history[1:]))


def test_elitism_is_the_default():
    assert GASettings().elitism is True and GASettings(**SMALL).elitism is True


@pytest.mark.parametrize("seed", range(4))
def test_best_so_far_never_rises_with_elitism(seed):
    res = GeneticAlgorithm(GASettings(**SMALL)).run(Rastrigin(), np.random.default_rng(seed))
    h = res.history["best_f"]
    assert len(h) == SMALL["generations"] and _rises(h) == 0
    assert res.f == h[-1] == min(h) and res.pop_f[0] == res.f


def test_without_elitism_the_best_is_lost_on_the_same_problem():
    """What the test above would see with elitism off (same seed): the best rises."""
    res = GeneticAlgorithm(GASettings(**SMALL, elitism=False)).run(Rastrigin(), np.random.default_rng(0))
    assert _rises(res.history["best_f"]) >= 1


@pytest.mark.parametrize("seed", range(3))
def test_elitism_keeps_the_only_feasible_individual(seed):
    p = Pinhole()
    res = GeneticAlgorithm(GASettings(**SMALL)).run(p, np.random.default_rng(seed), initial=p.c[None, :])
    assert res.history["best_violation"] == [0.0] * SMALL["generations"]
    assert res.history["best_f"] == [pytest.approx(0.2, abs=1e-12)] * SMALL["generations"]
    assert res.feasible and np.array_equal(res.best, p.c)


def test_without_elitism_the_only_feasible_individual_is_lost():
    p = Pinhole()
    res = GeneticAlgorithm(GASettings(**SMALL, elitism=False)).run(p, np.random.default_rng(0), initial=p.c[None, :])
    assert max(res.history["best_violation"]) > 0.0


def test_feasibility_first_comparison():
    """Feasible beats infeasible whatever f; feasible ones by f, infeasible ones by
    violation; ties are not "better".
    """
    assert _better_than(10.0, 0.0, -10.0, 1e-12) and not _better_than(-10.0, 1e-12, 10.0, 0.0)
    assert _better_than(1.0, 0.0, 2.0, 0.0) and not _better_than(2.0, 0.0, 1.0, 0.0)
    assert _better_than(9.0, 0.1, 1.0, 0.2) and not _better_than(1.0, 0.2, 9.0, 0.1)
    assert not _better_than(1.0, 0.0, 1.0, 0.0) and not _better_than(1.0, 0.3, 2.0, 0.3)
    assert _better_than(1.0, -0.0, 5.0, np.inf) and not _better_than(5.0, np.inf, 1.0, 0.0)
