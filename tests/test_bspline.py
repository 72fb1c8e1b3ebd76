"""Clamped B-splines: partition of unity, end interpolation, derivatives, exact span jerk."""

from __future__ import annotations

import numpy as np
import pytest

from capaman_nlp.model.bspline import ClampedBSpline, evaluate

CASES = [(4, 3), (5, 3), (8, 3), (12, 3), (9, 4), (10, 5)]


@pytest.mark.parametrize("n,d", CASES)
def test_partition_of_unity_and_end_interpolation(n, d):
    s = ClampedBSpline(n, d)
    u = np.linspace(0, 1, 101)
    B = s.basis_matrix(u)
    np.testing.assert_allclose(B.sum(axis=1), 1.0, atol=1e-14)
    assert np.all(B >= -1e-15)
    p = np.random.default_rng(n).normal(size=n)
    assert (B @ p)[0] == pytest.approx(p[0], abs=1e-14)
    assert (B @ p)[-1] == pytest.approx(p[-1], abs=1e-14)
    assert len(s.knots) == n + d + 1 and s.spans == n - d


@pytest.mark.parametrize("n,d", CASES)
def test_derivatives_against_finite_differences(n, d):
    s = ClampedBSpline(n, d)
    p = np.random.default_rng(2 * n).normal(size=n)
    # away from the knots, where the top derivative jumps
    u = (
        s.breakpoints[:-1, None] + np.diff(s.breakpoints)[:, None] * np.array([0.23, 0.61])
    ).ravel()
    h = 1e-6
    for k in range(d):
        fd = (s.basis_matrix(u + h, k) @ p - s.basis_matrix(u - h, k) @ p) / (2 * h)
        exact = s.basis_matrix(u, k + 1) @ p
        np.testing.assert_allclose(fd, exact, rtol=1e-6, atol=1e-6 * np.abs(exact).max())


def test_rest_to_rest_has_zero_end_velocity():
    s = ClampedBSpline(8)
    p = np.array([1.0, 1.0, 0.3, 2.0, -1.0, 0.5, 2.0, 2.0])
    v = s.basis_matrix([0.0, 1.0], 1) @ p
    np.testing.assert_allclose(v, 0.0, atol=1e-13)


@pytest.mark.parametrize("n", [4, 5, 8, 11])
def test_span_jerk_is_the_third_derivative_of_the_fitted_cubic(n):
    """Independent check: fit a cubic through 6 samples inside each span (numpy.polyfit)."""
    s = ClampedBSpline(n, 3)
    p = np.random.default_rng(n).normal(size=n)
    jerk = s.span_jerk_matrix() @ p
    b = s.breakpoints
    for k in range(s.spans):
        u = np.linspace(b[k] + 0.05 * (b[k + 1] - b[k]), b[k + 1] - 0.05 * (b[k + 1] - b[k]), 6)
        c3 = np.polyfit(u, s.basis_matrix(u) @ p, 3)[0]
        assert jerk[k] == pytest.approx(6 * c3, rel=1e-7, abs=1e-7)


def test_uniform_third_difference_is_wrong_next_to_clamped_ends():
    s = ClampedBSpline(8, 3)
    p = np.random.default_rng(0).normal(size=8)
    exact = s.span_jerk_matrix() @ p
    du = 1.0 / s.spans
    uniform = np.array([(-p[k] + 3 * p[k + 1] - 3 * p[k + 2] + p[k + 3]) / du**3 for k in range(5)])
    assert abs(uniform[0] - exact[0]) > 1e-3 * abs(exact[0])  # end spans differ
    assert abs(uniform[-1] - exact[-1]) > 1e-3 * abs(exact[-1])
    assert uniform[2] == pytest.approx(exact[2], rel=1e-12)  # the middle span agrees


def test_gauss_nodes_integrate_span_polynomials_exactly():
    s = ClampedBSpline(8)
    u, w = s.gauss_nodes(3)  # exact to degree 5 on each span
    assert w.sum() == pytest.approx(1.0, abs=1e-15)
    p = np.random.default_rng(3).normal(size=8)
    g = s.basis_matrix(u) @ p  # degree 3 per span, degree 5 exact with 3 nodes
    fine = np.linspace(0, 1, 200001)
    assert np.sum(w * g) == pytest.approx(np.trapezoid(s.basis_matrix(fine) @ p, fine), abs=1e-9)


def test_time_scaling():
    s = ClampedBSpline(8)
    cp = np.random.default_rng(1).normal(size=(3, 8))
    a1 = evaluate(s, cp, 0.5, np.array([0.1, 0.2]))
    a2 = evaluate(s, cp, 1.0, np.array([0.2, 0.4]))
    for k in range(4):
        np.testing.assert_allclose(a1[k], a2[k] * 2.0**k, rtol=1e-13)


def _scalar_cox_de_boor(t: np.ndarray, x: float, degree: int) -> list[list[float]]:
    """The recursion entry by entry in Python floats (the same IEEE operations, in the order
    the docstring of ``_cox_de_boor`` writes them): the reference for its vectorised form.
    """
    m = len(t) - 1
    last = max(k for k in range(m) if t[k + 1] > t[k])
    x = min(max(x, 0.0), 1.0)
    B = [
        float(t[k + 1] > t[k] and t[k] <= x and (x < t[k + 1] or (k == last and x == t[k + 1])))
        for k in range(m)
    ]
    stages = [B]
    for j in range(1, degree + 1):
        nxt = []
        for k in range(m - j):
            left, right = t[k + j] - t[k], t[k + j + 1] - t[k + 1]
            a = (x - t[k]) / left * B[k] if left > 0 else 0.0
            b = (t[k + j + 1] - x) / right * B[k + 1] if right > 0 else 0.0
            nxt.append(a + b)
        B = nxt
        stages.append(B)
    return stages


@pytest.mark.parametrize("n,d", CASES)
def test_the_vectorised_recursion_is_the_scalar_one_bit_for_bit(n, d):
    """Every stage, signed zeros included, at the knots, the ends, outside [0, 1] (clipped)
    and in between: the bases the NLP and the fine grid use are the recursion's own numbers.
    """
    from capaman_nlp.model.bspline import _cox_de_boor

    s = ClampedBSpline(n, d)
    rng = np.random.default_rng(n + d)
    u = np.concatenate([s.breakpoints, rng.random(40), [-0.1, 1.2, 1e-17, 1 - 1e-16]])
    stages = _cox_de_boor(s.knots, u, d)
    for i, x in enumerate(u):
        for got, ref in zip(stages, _scalar_cox_de_boor(s.knots, float(x), d)):
            row = np.array(ref)
            assert np.array_equal(got[i], row) and np.array_equal(
                np.signbit(got[i]), np.signbit(row)
            )
    assert all(S.flags.c_contiguous for S in stages)
