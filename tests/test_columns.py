"""``columnwise``: a CasADi function of one state on N states, the same numbers bit for bit
as CasADi's own call on (k, N) arrays, for every N (the chunks of its maps), for several
functions called in turn (its cache of maps is per function), and bad shapes refused.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from capaman_nlp.model.columns import CHUNK, chunks, columnwise
from capaman_nlp.model.dynamics import torque_function
from capaman_nlp.model.kinematics import pose_function


def _states(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    alpha = np.deg2rad(75.0) + 0.2 * rng.standard_normal((3, n))
    return alpha, rng.standard_normal((3, n)), rng.standard_normal((3, n))


@pytest.mark.parametrize("n", [0, 1, 2, 7, CHUNK - 1, CHUNK, CHUNK + 1, 2 * CHUNK + 283])
def test_chunks_cover_the_columns_once_in_powers_of_two(n):
    parts = chunks(n)
    starts = [s for s, _ in parts]
    widths = [w for _, w in parts]
    assert starts == list(np.cumsum([0, *widths])[:-1]) and sum(widths) == n
    assert all(w <= CHUNK and w & (w - 1) == 0 for w in widths)
    assert widths == sorted(widths, reverse=True)
    assert len([w for w in widths if w < CHUNK]) == bin(n % CHUNK).count("1")


@pytest.mark.parametrize("n", [1, 2, 283, CHUNK + 3])
def test_pose_and_torques_are_casadis_own_numbers_bit_for_bit(proto, n):
    p = proto.model_parameters
    alpha, dalpha, ddalpha = _states(n)
    pose = pose_function()
    ours = columnwise(pose, alpha, p)
    theirs = [np.array(y) for y in pose(alpha, p)]
    for name, y, ref in zip(("P", "R", "s", "reach"), ours, theirs):
        if name == "R":  # CasADi lays the N matrices side by side; ours are column-major
            ref = np.stack([ref[:, 3 * j : 3 * j + 3].ravel(order="F") for j in range(n)], 1)
        assert y.shape == ref.shape and np.array_equal(y, ref), name
    for model in ("simplified", "complete"):
        fun = torque_function(model)
        (tau,) = columnwise(fun, alpha, dalpha, ddalpha, p)
        assert np.array_equal(tau, np.array(fun(alpha, dalpha, ddalpha, p)))


def test_two_functions_in_turn_each_give_their_own_numbers(proto):
    """The maps are cached per function: alternating two with the same inputs and sizes
    never hands one the other's map.
    """
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    twice = ca.Function("f", [x, p], [2 * x + p[0]])
    square = ca.Function("f", [x, p], [x * x + p[1]])  # the same name and signature
    alpha, _, _ = _states(45)
    shared = np.array([1.0, -1.0])
    for _ in range(2):
        assert np.array_equal(columnwise(twice, alpha, shared)[0], 2 * alpha + 1.0)
        assert np.array_equal(columnwise(square, alpha, shared)[0], alpha * alpha - 1.0)


def test_no_columns_give_empty_outputs(proto):
    (P, R, s, reach) = columnwise(pose_function(), np.zeros((3, 0)), proto.model_parameters)
    assert P.shape == (3, 0) and R.shape == (9, 0) and s.shape == (3, 0) and reach.shape == (2, 0)


def test_bad_shapes_are_refused_by_input(proto):
    p = proto.model_parameters
    alpha, dalpha, _ = _states(4)
    with pytest.raises(ValueError, match="input 0 of pose"):
        columnwise(pose_function(), alpha[:2], p)
    with pytest.raises(ValueError, match="takes 2 inputs"):
        columnwise(pose_function(), alpha)
    with pytest.raises(ValueError, match="need one N"):
        columnwise(torque_function("complete"), alpha, dalpha[:, :3], dalpha, p)
