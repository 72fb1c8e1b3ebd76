"""Clamped uniform B-splines in normalised time u = t / Tt in [0, 1].

alpha(u) = sum_k p_k B_{k,d}(u), knots [0]*(d+1), 1/(n-d), ..., (n-d-1)/(n-d), [1]*(d+1)
(n control points, degree d, n - d knot spans). Derivatives use the exact recursion
on control points, d/du sum p_k B_{k,d} = sum q_k B_{k,d-1} with
q_k = d (p_{k+1} - p_k) / (t_{k+d+1} - t_{k+1}), written as a matrix D_d (n-1 x n), so

    d^j alpha/du^j (u) = B_{d-j}(u) D_{d-j+1} ... D_d p,
    d^j alpha/dt^j     = Tt^-j d^j alpha/du^j.

For the cubic (d = 3) the third derivative is piecewise constant: the n - 3 entries of
D_1 D_2 D_3 p are exactly the jerks du^3 on the n - 3 spans. (The uniform third
difference (-p_k + 3p_(k+1) - 3p_(k+2) + p_(k+3)) (n-3)^3 is wrong on the spans next
to the clamped ends, where the knots repeat.) For d > 3 they are the control points
of the jerk spline and bound it (convex hull).

Evaluation matrices are constant, so the NLP uses them as data: values at fixed
samples are linear in the control points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np


@dataclass(frozen=True)
class ClampedBSpline:
    """A clamped uniform B-spline basis with ``n`` control points of ``degree``."""

    n: int
    degree: int = 3

    def __post_init__(self) -> None:
        if self.degree < 1 or self.n < self.degree + 1:
            raise ValueError(f"need n >= degree + 1 >= 2, got n={self.n}, degree={self.degree}")

    @property
    def spans(self) -> int:
        """Number of non-empty knot spans."""
        return self.n - self.degree

    @cached_property
    def knots(self) -> np.ndarray:
        """(n + d + 1,) knot vector on [0, 1]."""
        d = self.degree
        inner = np.linspace(0.0, 1.0, self.spans + 1)
        return np.concatenate([np.zeros(d), inner, np.ones(d)])

    @cached_property
    def breakpoints(self) -> np.ndarray:
        """(spans + 1,) distinct knots 0 = u_0 < ... < u_S = 1."""
        return np.linspace(0.0, 1.0, self.spans + 1)

    def _diff_matrix(self, degree: int) -> np.ndarray:
        """D_degree: control points of the derivative of a degree-``degree`` spline on the
        same knot vector (with one fewer clamp at each end).
        """
        t = self.knots
        n = self.n - (self.degree - degree)  # control points at this degree
        off = self.degree - degree  # knots dropped at each end
        D = np.zeros((n - 1, n))
        for k in range(n - 1):
            span = t[off + k + degree + 1] - t[off + k + 1]
            D[k, k], D[k, k + 1] = -degree / span, degree / span
        return D

    def derivative_control_map(self, order: int) -> np.ndarray:
        """(n - order, n) map from control points to those of the ``order``-th derivative."""
        return self._control_maps[order].copy()

    @cached_property
    def _control_maps(self) -> list[np.ndarray]:
        """The maps of :meth:`derivative_control_map` for orders 0..degree, made once."""
        maps = [np.eye(self.n)]
        for j in range(self.degree):
            maps.append(self._diff_matrix(self.degree - j) @ maps[-1])
        return maps

    def _basis(self, u: np.ndarray, degree: int) -> np.ndarray:
        """(len(u), n - (d - degree)) Cox-de Boor basis of ``degree`` on the trimmed knots."""
        off = self.degree - degree
        return _cox_de_boor(self.knots[off : len(self.knots) - off], u, degree)[-1]

    def basis_matrix(self, u: np.ndarray, order: int = 0) -> np.ndarray:
        """(len(u), n) matrix A with d^order alpha/du^order (u_j) = (A p)_j.

        Args:
            u: sample points in [0, 1]; order: derivative order 0..degree.
        """
        if not 0 <= order <= self.degree:
            raise ValueError(f"order must be in 0..{self.degree}, got {order}")
        return self._basis(u, self.degree - order) @ self._control_maps[order]

    def basis_matrices(self, u: np.ndarray) -> list[np.ndarray]:
        """[A_0, ..., A_degree], A_k of :meth:`basis_matrix` (u, k), from one Cox-de Boor
        recursion on the whole knot vector: its degree d - k stage, without the functions
        that vanish on the clamped ends, is the basis of the trimmed knots (the same
        numbers, bit for bit).
        """
        d = self.degree
        stages = _cox_de_boor(self.knots, u, d)
        out = []
        for k in range(d + 1):
            S = stages[d - k]
            out.append((S[:, k : S.shape[1] - k] if k else S) @ self._control_maps[k])
        return out

    def span_jerk_matrix(self) -> np.ndarray:
        """(n - 3, n) map p -> d^3 alpha/du^3 coefficients (per span, exact for d = 3)."""
        return self.derivative_control_map(3)

    def gauss_nodes(self, per_span: int) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Legendre nodes and weights on [0, 1], ``per_span`` on each knot span.

        Returns (u, w): (spans * per_span,) each; sum(w) = 1.
        """
        x, w = np.polynomial.legendre.leggauss(per_span)
        b = self.breakpoints
        h = np.diff(b)
        u = (b[:-1, None] + h[:, None] * (x[None, :] + 1.0) / 2.0).ravel()
        ww = (h[:, None] * w[None, :] / 2.0).ravel()
        return u, ww


def _cox_de_boor(t: np.ndarray, u: np.ndarray, degree: int) -> list[np.ndarray]:
    """The B-spline bases of degrees 0..``degree`` on the knots ``t`` at ``u`` (clipped to
    [0, 1]): (len(u), len(t) - 1 - j) each, by the recursion
    B_k,j = (u - t_k)/(t_k+j - t_k) B_k,j-1 + (t_k+j+1 - u)/(t_k+j+1 - t_k+1) B_k+1,j-1,
    a term left out (0) where its knot span is empty. Computed with the functions along the
    rows (each stage (functions, len(u)), the points contiguous: twice as fast at a
    thousand points), then returned C-ordered as (len(u), functions).
    """
    m = len(t) - 1  # degree-0 functions
    u = np.clip(np.asarray(u, dtype=float).ravel(), 0.0, 1.0)[None, :]
    # degree 0: half-open spans, the last non-empty span closed at u = 1
    lo, hi = t[:-1, None], t[1:, None]
    last = (np.arange(m) == np.flatnonzero(t[1:] > t[:-1]).max())[:, None]
    B = ((hi > lo) & (u >= lo) & ((u < hi) | (last & (u == hi)))).astype(float)
    stages = [B]
    for j in range(1, degree + 1):
        left, right = t[j:m] - t[: m - j], t[j + 1 : m + 1] - t[1 : m - j + 1]
        a = (u - t[: m - j, None]) / np.where(left > 0, left, 1.0)[:, None] * B[:-1]
        a[left <= 0] = 0.0
        b = (t[j + 1 : m + 1, None] - u) / np.where(right > 0, right, 1.0)[:, None] * B[1:]
        b[right <= 0] = 0.0
        B = a + b
        stages.append(B)
    return [np.ascontiguousarray(S.T) for S in stages]


@lru_cache(maxsize=64)
def spline_of(n: int, degree: int = 3) -> ClampedBSpline:
    """The shared :class:`ClampedBSpline` of ``n`` control points and ``degree``: immutable,
    so one instance serves every caller and its knots and derivative maps are made once.
    """
    return ClampedBSpline(n, degree)


def evaluate(
    spline: ClampedBSpline, control_points: np.ndarray, travel_time: float, t: np.ndarray
) -> list[np.ndarray]:
    """Alpha and its time derivatives 1..3 at times ``t`` [s].

    Args:
        control_points: (3, n) [rad]; travel_time: Tt [s]; t: (N,) times in [0, Tt].

    Returns:
        [alpha, alpha', alpha'', alpha'''], each (3, N), in rad, rad/s, rad/s^2, rad/s^3.
    """
    u = np.asarray(t, dtype=float) / travel_time
    cp = np.asarray(control_points, dtype=float)
    return [(A @ cp.T).T / travel_time**k for k, A in enumerate(spline.basis_matrices(u)[:4])]


def refit(
    control_points: np.ndarray, degree: int, n: int, fixed: int, samples: int = 400
) -> np.ndarray:
    """(3, n) control points of a clamped uniform spline with ``n`` points that is closest in
    least squares (``samples`` uniform u in [0, 1]) to the one of ``control_points`` (3, m),
    with its ``fixed`` first and last points equal to the given spline's end points (the
    rest ends: v = 0, and a = 0 for ``fixed`` = 3). Where the knots nest (m - d divides
    n - d) the curve is the same one: knot insertion is exact.
    """
    cp = np.asarray(control_points, dtype=float)
    u = np.linspace(0.0, 1.0, samples)
    target = ClampedBSpline(cp.shape[1], degree).basis_matrix(u) @ cp.T  # (samples, 3) rad
    B = ClampedBSpline(n, degree).basis_matrix(u)  # (samples, n)
    out = np.empty((3, n))
    out[:, :fixed] = cp[:, :1]
    out[:, n - fixed :] = cp[:, -1:]
    inner = slice(fixed, n - fixed)
    rhs = target - B[:, :fixed] @ out[:, :fixed].T - B[:, n - fixed :] @ out[:, n - fixed :].T
    out[:, inner] = np.linalg.lstsq(B[:, inner], rhs, rcond=None)[0].T
    return out
