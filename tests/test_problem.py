"""Problem files: the shipped ones load; every malformed input gives one ProblemError."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from helpers import PROBLEMS, ROOT, base_dict, cli, del_key, set_key

from capaman_nlp import ProblemError, UnreachablePoseError, load_problem, problem_from_dict


def test_shipped_problems_match_the_paper(proto, robust):
    g, m = proto.geometry, proto.masses
    assert (g.a, g.b, g.h, g.r_p, g.r_b, g.stroke) == (
        0.2,
        0.08,
        0.116,
        0.1095,
        0.1095,
        (-0.05, 0.05),
    )
    assert (m.platform, m.crank, m.coupler, m.bar) == (2.912, 0.103, 0.547, 0.1)
    g, m = robust.geometry, robust.masses
    assert (g.a, g.b, g.h, g.r_p, g.r_b, g.stroke) == (0.8, 0.4, 0.6, 0.5, 0.5, (-0.1, 0.1))
    assert (m.platform, m.crank, m.coupler, m.bar) == (10.0, 0.6, 1.0, 1.0)
    for p in (proto, robust):
        assert p.limits.alpha_deg == ((60, 90), (50, 120), (80, 100))
        assert p.limits.time == (0.1, 0.5)
        assert p.objective.weights == (0.3, 0.3, 0.4)
        assert p.trajectory.initial_time == 0.3


def test_default_initial_trajectory(proto):
    cp = proto.initial_control_points_rad
    n = proto.trajectory.control_points
    assert cp.shape == (3, n)
    m = proto.trajectory.fixed_ends  # v = a = 0: three at each end
    assert m == 3
    for k in range(m):
        np.testing.assert_array_equal(cp[:, k], proto.start_rad)
    np.testing.assert_allclose(cp[:, -m:], np.repeat(proto.end_rad[:, None], m, 1), atol=1e-15)
    steps = np.diff(cp[:, m - 1 : n - m + 1], axis=1)
    np.testing.assert_allclose(steps, steps[:, :1].repeat(steps.shape[1], 1), atol=1e-15)


def test_default_platform_inertia_is_a_thin_plate(proto):
    m, r = proto.masses.platform, proto.geometry.r_p
    assert proto.platform_inertia == pytest.approx((m * r * r / 8, m * r * r / 8, m * r * r / 4))


def test_round_trip_and_replace(proto):
    again = problem_from_dict(proto.to_dict())
    assert again == proto
    heavier = proto.replace({"masses.platform": 4.0, "limits.alpha_deg.1.0": 55})
    assert heavier.masses.platform == 4.0 and heavier.limits.alpha_deg[1] == (55, 120)
    assert heavier.platform_inertia[2] == pytest.approx(4.0 * 0.1095**2 / 4)  # plate follows mass
    with pytest.raises(ProblemError) as e:
        proto.replace({"masses.nothing": 1})
    assert e.value.key == "masses.nothing"


_set, _del = set_key, del_key


CASES = [  # (change, expected key)
    (lambda d: _set(d, "colour", "red"), "colour"),
    (lambda d: _set(d, "geometry.c", 0.2), "geometry.c"),
    (lambda d: _set(d, "trajectory.knots", [0, 1]), "trajectory.knots"),
    (lambda d: _del(d, "masses"), "masses"),
    (lambda d: _del(d, "geometry.b"), "geometry.b"),
    (lambda d: _del(d, "trajectory.start_deg"), "trajectory.start_deg"),
    (lambda d: _set(d, "geometry", [1, 2]), "geometry"),
    (lambda d: _set(d, "geometry.b", "80 mm"), "geometry.b"),
    (lambda d: _set(d, "geometry.b", True), "geometry.b"),
    (lambda d: _set(d, "geometry.b", None), "geometry.b"),
    (lambda d: _set(d, "geometry.b", float("nan")), "geometry.b"),
    (lambda d: _set(d, "geometry.h", float("inf")), "geometry.h"),
    (lambda d: _set(d, "geometry.b", 0.0), "geometry.b"),
    (lambda d: _set(d, "geometry.r_p", -0.1), "geometry.r_p"),
    (lambda d: _set(d, "masses.platform", 0), "masses.platform"),
    (lambda d: _set(d, "masses.bar", -1.0), "masses.bar"),
    (lambda d: _set(d, "geometry.stroke", [0.05, -0.05]), "geometry.stroke"),
    (lambda d: _set(d, "limits.alpha_deg", [[60, 90], [50, 120]]), "limits.alpha_deg"),
    (lambda d: _set(d, "limits.alpha_deg.1", [120, 50]), "limits.alpha_deg.1"),
    (lambda d: _set(d, "limits.alpha_deg.2", [80]), "limits.alpha_deg.2"),
    (lambda d: _set(d, "limits.time", [0.5, 0.1]), "limits.time"),
    (lambda d: _set(d, "limits.time", [0.1, 0.3, 0.5]), "limits.time"),
    (lambda d: _set(d, "limits.time", [[0.1, 0.5]]), "limits.time"),
    (lambda d: _set(d, "limits.torque", [5, -5]), "limits.torque.0"),
    (lambda d: _set(d, "limits.torque", [[-1, 1], [-1, 1]]), "limits.torque"),
    (lambda d: _set(d, "trajectory.start_deg.0", 95.0), "trajectory.start_deg.0"),
    (lambda d: _set(d, "trajectory.end_deg.2", 79.0), "trajectory.end_deg.2"),
    (lambda d: _set(d, "trajectory.start_deg", [70, 60]), "trajectory.start_deg"),
    (lambda d: _set(d, "trajectory.control_points", 3), "trajectory.control_points"),
    (lambda d: _set(d, "trajectory.control_points", 7.5), "trajectory.control_points"),
    (lambda d: _set(d, "trajectory.degree", 2), "trajectory.degree"),
    (lambda d: _set(d, "trajectory.initial_time", 0), "trajectory.initial_time"),
    (
        lambda d: _set(d, "trajectory.initial_control_points_deg", [[70] * 8] * 3),
        "trajectory.initial_control_points_deg.0",
    ),
    (lambda d: _set(d, "objective.weights", [0.5, -0.1, 0.6]), "objective.weights.1"),
    (lambda d: _set(d, "objective.weights", [0, 0, 0]), "objective.weights"),
    (lambda d: _set(d, "objective.weights", [1, 0]), "objective.weights"),
    (lambda d: _set(d, "objective.energy", "kinetic"), "objective.energy"),
    (lambda d: _set(d, "platform_inertia", [1.0, 1.0, 3.0]), "platform_inertia"),
    (lambda d: _set(d, "platform_inertia", [1.0, 0.0, 1.0]), "platform_inertia.1"),
    (lambda d: _set(d, "gravity", -9.81), "gravity"),
    (
        lambda d: (
            _set(d, "transcription.nodes_per_span", 0)
            if "transcription" in d
            else _set(d, "transcription", {"nodes_per_span": 0})
        ),
        "transcription.nodes_per_span",
    ),
    (lambda d: _set(d, "name", ""), "name"),
]


@pytest.mark.parametrize("change,key", CASES, ids=[k for _, k in CASES])
def test_malformed_problem_is_rejected_with_its_key(change, key):
    d = change(copy.deepcopy(base_dict()))
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert e.value.key == key
    assert key in str(e.value)


def test_unreachable_pose_is_rejected():
    d = base_dict()
    d["geometry"]["r_p"] = 0.005  # a tiny platform cannot close legs at unequal heights
    with pytest.raises(UnreachablePoseError) as e:
        problem_from_dict(d)
    assert e.value.key == "trajectory.start_deg"
    assert e.value.value == [70.0, 60.0, 85.0]


def test_pose_outside_the_stroke_loads_but_is_flagged():
    """The pose exists, so the file is valid; inspect warns and no plan can be feasible."""
    from capaman_nlp.apps.inspect import overview
    from capaman_nlp.problem import pose_check

    d = base_dict()
    d["geometry"]["stroke"] = [-0.01, 0.01]
    p = problem_from_dict(d)
    assert "WARNING: strokes outside geometry.stroke" in overview(p)
    with pytest.raises(ProblemError) as e:
        pose_check(p, p.start_rad, "trajectory.start_deg")
    assert "stroke" in e.value.reason


@pytest.mark.parametrize(
    "text,reason",
    [
        (None, "cannot be read"),
        ("", "is empty"),
        ("# only a comment\n", "is empty"),
        ("a: [1, 2\n", "not valid YAML"),
        ("- 1\n- 2\n", "must hold a mapping"),
        ("just text\n", "must hold a mapping"),
    ],
)
def test_bad_files(tmp_path, text, reason):
    path = tmp_path / "p.yaml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ProblemError) as e:
        load_problem(path)
    assert e.value.key == "<file>" and reason in e.value.reason


def test_cli_reports_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        (PROBLEMS / "capaman_prototype.yaml").read_text().replace("b: 0.080", "b: -0.080")
    )
    out = tmp_path / "out"
    for cmd in (
        ["inspect", "--problem", str(bad)],
        ["solve", "--problem", str(bad), "--out", str(out)],
    ):
        r = cli(*cmd, cwd=ROOT)
        assert r.returncode == 2
        assert (
            r.stderr.strip().count("\n") == 0 and "geometry.b" in r.stderr and "-0.08" in r.stderr
        )
        assert "Traceback" not in r.stderr
    assert not out.exists()
