"""Inverse kinematics of the platform centre (model/inverse.py) and platform-space targets
of a problem (problem/targets.py).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from capaman_nlp.exceptions import InverseKinematicsError, ProblemError, UnreachablePoseError
from capaman_nlp.model import inverse_kinematics
from capaman_nlp.model.inverse import newton, position_function
from capaman_nlp.model.kinematics import platform_pose
from capaman_nlp.problem import load_problem
from capaman_nlp.problem.targets import box_seeds, resolve_platform_target

KEY = "trajectory.waypoints.2.platform_m"


@pytest.fixture(scope="module")
def pr():
    return load_problem("capaman_prototype")


def random_poses(pr, n, seed):
    """``n`` crank poses [rad] drawn uniformly in the prototype's crank box (all exist)."""
    lim = pr.alpha_limits_rad
    rng = np.random.default_rng(seed)
    alphas = lim[:, 0] + rng.random((n, 3)) * (lim[:, 1] - lim[:, 0])
    for a in alphas:
        assert np.all(np.array(position_function()(a, pr.model_parameters)[3]) > 0)
    return alphas


def P_of(pr, alpha):
    return platform_pose(pr, alpha)[0]


def det_J(pr, alpha):
    return np.linalg.det(np.array(position_function()(alpha, pr.model_parameters)[1]))


def test_jacobian_matches_finite_differences(pr):
    h = 1e-6
    for a in random_poses(pr, 10, seed=1):
        J = np.array(position_function()(a, pr.model_parameters)[1])
        fd = np.column_stack(
            [(P_of(pr, a + h * e) - P_of(pr, a - h * e)) / (2 * h) for e in np.eye(3)]
        )
        assert np.max(np.abs(J - fd)) < 1e-9 * np.max(np.abs(J)) + 1e-12


def test_round_trip_on_random_reachable_poses(pr):
    """DK(IK(P)) = P to 1e-10 m from the start pose; the angles are the originals exactly
    where the original lies on the start's side of the singular surface det(dP/dalpha) = 0,
    and the other branch's originals come back from a seed near them.
    """
    side = np.sign(det_J(pr, pr.start_rad))
    same = 0
    for a in random_poses(pr, 60, seed=2):
        P = P_of(pr, a)
        ik = inverse_kinematics(pr, P, pr.start_rad)
        assert np.linalg.norm(P_of(pr, ik) - P) <= 1e-10
        if np.sign(det_J(pr, a)) == side:
            same += 1
            np.testing.assert_allclose(ik, a, atol=1e-9)
        near = a + np.array([0.02, -0.015, 0.01])
        ik2 = inverse_kinematics(
            pr, P, [pr.start_rad, near], alpha_limits=pr.alpha_limits_rad, stroke=pr.geometry.stroke
        )
        np.testing.assert_allclose(ik2, a, atol=1e-9)
    assert 30 <= same < 60  # both branches are drawn


def test_newton_converges_quadratically(pr):
    target = P_of(pr, np.radians([80.0, 100.0, 95.0]))  # across the singular surface from the start
    run = newton(pr, target, pr.start_rad)
    assert run.converged and run.residuals[-1] <= 1e-12 and run.iterations <= 12
    r = np.array(run.residuals)
    tail = [k for k in range(len(r) - 1) if r[k] < 1e-4]
    assert len(tail) >= 3
    assert all(
        run.steps[k] == 1.0 and r[k + 1] <= 1e5 * r[k] ** 2 for k in tail
    )  # |r+| <= C |r|^2, C [1/m]
    assert r[-1] / r[-2] < 1e-4


def test_home_seed_and_several_seeds(pr):
    home = np.radians([90.0, 90.0, 90.0])
    for a in random_poses(pr, 10, seed=3):
        assert (
            np.linalg.norm(P_of(pr, inverse_kinematics(pr, P_of(pr, a), home)) - P_of(pr, a))
            <= 1e-10
        )
    # Straight below home: two mirror solutions (all cranks tilted one way or the other).
    # The seed nearest the target in platform space decides, in whatever order given.
    low, high = np.radians([66.0] * 3), np.radians([120.0] * 3)
    for seeds in ([low, high], [high, low]):
        np.testing.assert_allclose(
            np.degrees(inverse_kinematics(pr, [0, 0, 0.19], seeds)), 67.668355, atol=1e-6
        )
    np.testing.assert_allclose(
        np.degrees(inverse_kinematics(pr, [0, 0, 0.19], high)), 112.331645, atol=1e-6
    )


def test_a_target_at_a_crank_limit_is_admitted_inside_the_box(pr):
    lim = pr.alpha_limits_rad
    a = np.array([lim[0, 0], np.radians(70.0), lim[2, 1]])
    ik = inverse_kinematics(
        pr, P_of(pr, a), pr.start_rad, alpha_limits=lim, stroke=pr.geometry.stroke
    )
    assert np.all(ik >= lim[:, 0]) and np.all(ik <= lim[:, 1])
    np.testing.assert_allclose(ik, a, atol=1e-10)


@pytest.mark.parametrize(
    "target, kind, words",
    [
        ([1.0, 0.0, 0.15], "unreachable", "no crank angles reach it"),  # far away
        ([0.0, 0.0, 0.25], "height", "above the reachable height b + h = 0.196 m"),
        (
            [0.0, 0.0, 0.19],
            "alpha_limits",
            "crank 3 at 67.6684 deg, outside its limits [80, 100] deg",
        ),
    ],
)
def test_unreachable_targets_say_why(pr, target, kind, words):
    with pytest.raises(InverseKinematicsError) as info:
        inverse_kinematics(
            pr, target, pr.start_rad, alpha_limits=pr.alpha_limits_rad, stroke=pr.geometry.stroke
        )
    assert info.value.kind == kind and words in info.value.reason
    assert isinstance(info.value, UnreachablePoseError) and info.value.target == target
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.kind == kind


def test_outside_the_crank_limits_names_the_crank(pr):
    a = np.radians([55.0, 60.0, 85.0])  # crank 1 below its 60 deg limit
    with pytest.raises(InverseKinematicsError) as info:
        inverse_kinematics(pr, P_of(pr, a), a + 0.01, alpha_limits=pr.alpha_limits_rad)
    assert info.value.kind == "alpha_limits" and "crank 1 at 55 deg" in info.value.reason
    np.testing.assert_allclose(info.value.alpha, a, atol=1e-9)


def test_outside_the_strokes_names_the_slider(pr):
    a = np.radians([60.0, 50.0, 100.0])
    s = platform_pose(pr, a)[2]
    i = int(np.argmax(np.abs(s)))
    bound = 0.5 * float(np.max(np.abs(s)))
    with pytest.raises(InverseKinematicsError) as info:
        inverse_kinematics(
            pr, P_of(pr, a), a, alpha_limits=pr.alpha_limits_rad, stroke=(-bound, bound)
        )
    assert info.value.kind == "stroke" and f"slider stroke {i + 1} = " in info.value.reason
    assert f"outside the stroke range [{-bound:.6g}, {bound:.6g}] m" in info.value.reason


def test_resolve_platform_target_round_trips_within_the_limits(pr):
    lim = pr.alpha_limits_rad
    for a in random_poses(pr, 5, seed=4):
        P = P_of(pr, a)
        for seeds in (None, pr.start_rad, [pr.start_rad, pr.end_rad]):
            ik = resolve_platform_target(pr, KEY, P.tolist(), seeds)
            assert np.all(ik >= lim[:, 0]) and np.all(ik <= lim[:, 1])
            assert np.linalg.norm(P_of(pr, ik) - P) <= 1e-10
    seeds = box_seeds(lim)
    assert seeds.shape == (9, 3) and np.all(seeds > lim[:, 0]) and np.all(seeds < lim[:, 1])


def test_resolve_platform_target_falls_back_on_the_box_seeds(pr):
    """A seed that leads nowhere admissible (the mirror branch, outside the box) is not the end."""
    target = P_of(pr, np.radians([75.0, 70.0, 95.0]))
    with pytest.raises(InverseKinematicsError):
        inverse_kinematics(
            pr, target, np.radians([120.0, 120.0, 120.0]), alpha_limits=pr.alpha_limits_rad
        )
    ik = resolve_platform_target(pr, KEY, list(target), np.radians([120.0, 120.0, 120.0]))
    assert np.linalg.norm(P_of(pr, ik) - target) <= 1e-10


@pytest.mark.parametrize(
    "target, words",
    [
        ([0.0, 0.0, 0.25], "unreachable: z = 0.25 m is above the reachable height"),
        ([1.0, 0.0, 0.15], "unreachable: no crank angles reach it"),
        ([0.0, 0.0, 0.19], "unreachable (limits.alpha_deg): the solution"),
    ],
)
def test_problem_errors_name_the_key(pr, target, words):
    with pytest.raises(UnreachablePoseError) as info:
        resolve_platform_target(pr, KEY, target, pr.start_rad)
    assert (
        isinstance(info.value, ProblemError)
        and info.value.key == KEY
        and info.value.value == target
    )
    assert str(info.value).startswith(f"{KEY} = ") and words in info.value.reason


def test_problem_error_for_a_stroke(pr):
    tight = pr.replace({"geometry.stroke": [-0.01, 0.01]})
    a = np.radians([60.0, 50.0, 100.0])
    with pytest.raises(UnreachablePoseError) as info:
        resolve_platform_target(tight, "trajectory.start_m", P_of(pr, a), a)
    assert (
        info.value.key == "trajectory.start_m"
        and "unreachable (geometry.stroke): " in info.value.reason
    )


@pytest.mark.parametrize(
    "target", [[0.0, 0.0], "up", [0.0, float("nan"), 0.1], [0.0, 0.0, 1e9], [True, 0, 0.1]]
)
def test_malformed_targets_name_the_key(pr, target):
    with pytest.raises(ProblemError) as info:
        resolve_platform_target(pr, KEY, target, pr.start_rad)
    assert info.value.key.startswith(KEY)
