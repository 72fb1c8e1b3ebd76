"""Where the kinematic limits of a cubic clamped B-spline become rows, and its exact
velocity maxima (:mod:`.time_optimal`'s linear programs).

In u = t / T the k-th derivative of a leg's angle is M p for a constant matrix M, so a
limit |d^k alpha/dt^k| <= lim is the pair of rows +-M p <= lim T^k at chosen points: the
velocity at the knots and at :data:`VELOCITY_SAMPLES` of each span (the exact maximum in
between is :func:`velocity_peaks`, a quadratic's vertex), the acceleration at the knots
(exact: it is piecewise linear), the jerk per span (exact: piecewise constant). What every
leg shares of those rows is made once per size (:func:`initial_pieces`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..model.bspline import ClampedBSpline, spline_of

__all__ = [
    "KINDS",
    "VELOCITY_SAMPLES",
    "cubic",
    "initial_pieces",
    "peak_data",
    "pieces",
    "spline_rows",
    "velocity_peaks",
]

KINDS = ("velocity", "acceleration", "jerk")
#: Where in each span (x in (0, 1)) the velocity rows are, beside the knots.
VELOCITY_SAMPLES = (0.5,)


def cubic(n: int) -> ClampedBSpline:
    """The cubic with ``n`` control points (the shared instance)."""
    return spline_of(n, 3)


@lru_cache(maxsize=32)
def spline_rows(n: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The cubic with ``n`` control points: kind -> (M, u, span), M p the kind's derivative
    in u at the row points u of spans ``span``: velocity at the knots and at
    :data:`VELOCITY_SAMPLES` of every span, acceleration at the knots, jerk per span; and
    ``peaks``: alpha' at each span's start, middle and end (:func:`velocity_peaks`).
    """
    sp = cubic(n)
    b, spans = sp.breakpoints, np.arange(sp.spans)
    at_knots = np.minimum(np.arange(len(b)), sp.spans - 1)
    inner = [b[:-1] + (b[1:] - b[:-1]) * x for x in VELOCITY_SAMPLES]
    uv = np.concatenate([b, *inner])
    sv = np.concatenate([at_knots, *[spans] * len(inner)])
    thirds = np.stack([b[:-1], (b[:-1] + b[1:]) / 2, b[1:]], axis=1).ravel()
    return {
        "velocity": (sp.basis_matrix(uv, 1), uv, sv),
        "acceleration": (sp.basis_matrix(b, 2), b, at_knots),
        "jerk": (sp.span_jerk_matrix(), b[:-1], spans),
        "peaks": (sp.basis_matrix(thirds, 1), thirds, np.repeat(spans, 3)),
    }


def velocity_peaks(n: int, cp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact largest |alpha'(u)| (in u: times 1/T for rad/s) on each span of one leg's
    control points ``cp`` (n,), and where: ((spans,) values, (spans,) u). On a span alpha'
    is a quadratic q(x) = q0 + B x + C x^2 of the span's own x in [0, 1]; its extremes are
    its ends and, when 0 < -B/2C < 1, its vertex.
    """
    P, start, width = peak_data(n)
    q = (P @ cp).reshape(-1, 3)
    q0, qm, q1 = q[:, 0], q[:, 1], q[:, 2]
    B, C = 4 * qm - 3 * q0 - q1, 2 * (q0 + q1) - 4 * qm
    with np.errstate(divide="ignore", invalid="ignore"):  # C = 0: inf or nan, no vertex
        xv = -B / (2 * C)
        inside = (xv > 0) & (xv < 1)
        vertex = np.where(inside, np.abs(q0 + (B + C * xv) * xv), 0.0)
    e0, e1 = np.abs(q0), np.abs(q1)
    ends = np.maximum(e0, e1)
    at_vertex = vertex > ends
    x = np.where(at_vertex, xv, (e1 > e0).astype(float))
    return np.where(at_vertex, vertex, ends), start + x * width


@lru_cache(maxsize=32)
def peak_data(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the (3 spans, n) map to alpha' at each span's start, middle and end, the spans'
    starts, their widths), in u.
    """
    b = cubic(n).breakpoints
    return spline_rows(n)["peaks"][0], b[:-1], np.diff(b)


def pieces(M: np.ndarray, f: int, u: np.ndarray, span: np.ndarray) -> tuple[np.ndarray, ...]:
    """What every leg's rows of M share: (the free columns of M over their norms nu, nu,
    the row sums of the ``f`` fixed columns at each end, u, span), and the same row sums of
    the rows the ends alone fix (nu = 0): those are no LP rows but a floor on T (zero at a
    rest end, where v = 0; not at the middle knot of the fewest control points).
    """
    n = M.shape[1]
    free = M[:, f : n - f]
    nu = np.sqrt(np.einsum("ij,ij->i", free, free))
    keep = nu > 1e-12 * max(float(np.abs(M).max()), 1.0)
    s0, s1 = M[:, :f].sum(axis=1), M[:, n - f :].sum(axis=1)
    return (
        free[keep] / nu[keep, None],
        nu[keep],
        s0[keep],
        s1[keep],
        u[keep],
        span[keep],
        s0[~keep],
        s1[~keep],
    )


@lru_cache(maxsize=64)
def initial_pieces(n: int, f: int, kind: str) -> tuple[np.ndarray, ...]:
    """:func:`pieces` of a kind's initial rows (:func:`spline_rows`), made once."""
    M, u, span = spline_rows(n)[kind]
    return pieces(M, f, u, span)
