"""The segments of a task in the decision vector: which control points are free, which
the points of the task fix, and the junction states of fly-through points.

Segment k is a clamped B-spline with n control points on u = t / T_k, between task
points k and k + 1 (:mod:`capaman_nlp.problem.task`). At a rest its first (last) m
control points equal the point (m = 3: v = a = 0; m = 2: v = 0). At a fly-through point
with junction rate v and acceleration a (decision variables, shared by the two segments
that meet there, so C2 continuity holds by construction), the end's three control points
follow from the basis derivatives at u = 0 (b1, b2, nonzero on the first 2 and 3 points):

    p0 = P,   p1 = P + v T / b1_1,   p2 = (a T^2 - b2_0 p0 - b2_1 p1) / b2_2,

and mirrored at u = 1. They are linear in (P, v T, a T^2), so the whole assembly is
an exact, smooth MX expression, and the GA's individuals satisfy the continuity too.
Such derived control points are not bounded by the crank box as free ones are: the
``hull`` constraint group holds them in it (the convex hull keeps the angles there).

A run-in plan (:mod:`capaman_nlp.problem.task`) of K periods shares one junction state
among every visit of a cycle point, and lists in ``repeats`` the segments that repeat
an earlier one (the ``period`` rows of the NLP make them equal).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..model.bspline import ClampedBSpline
from ..problem.task import fixed_counts, period_repeats


@dataclass(frozen=True)
class SegmentLayout:
    """The structure of a task's decision vector (module doc).

    Attributes:
        n: control points per segment; ends: (left, right) fixed counts per segment;
        junction: per task point, the index of its junction state (fly-through points;
        the start and end of a cycle that flies through its start share one), or -1;
        free: free control points per segment; repeats: (segment, the earlier segment it
        repeats) of a run-in plan.
    """

    n: int
    ends: tuple[tuple[int, int], ...]
    junction: tuple[int, ...]
    repeats: tuple[tuple[int, int], ...] = ()

    @classmethod
    def of(
        cls, n: int, rest: list[bool], rest_fixed: int, cycle: bool, periods: int = 0
    ) -> SegmentLayout:
        """From the rest flags of the task's S + 1 points (and a run-in plan's ``periods``)."""
        fixed = fixed_counts(rest, rest_fixed, cycle)
        period = (len(rest) - 1) // periods if periods else 0
        junction: list[int] = []
        index: dict[int, int] = {}  # a run-in plan: the junction of each cycle point
        for k, r in enumerate(rest):
            if r:
                junction.append(-1)
            elif cycle and not periods and k == len(rest) - 1:
                junction.append(junction[0])  # the wrap: the start's junction
            else:
                key = k % period if periods else k
                junction.append(index.setdefault(key, len(index)))
        ends = tuple((fixed[k], fixed[k + 1]) for k in range(len(rest) - 1))
        return cls(
            n=n,
            ends=ends,
            junction=tuple(junction),
            repeats=tuple(period_repeats(len(rest), periods)),
        )

    @property
    def segments(self) -> int:
        """Number of segments S."""
        return len(self.ends)

    @property
    def junctions(self) -> int:
        """Number of junction states (fly-through points)."""
        return max(self.junction) + 1 if max(self.junction) >= 0 else 0

    @property
    def free(self) -> list[int]:
        """Free control points of each segment."""
        return [self.n - a - b for a, b in self.ends]

    def free_of(self, control_points: np.ndarray) -> np.ndarray:
        """(3, sum free) free control points of full ones (S, 3, n), segment after segment."""
        cp = np.asarray(control_points)
        return np.concatenate(
            [cp[k][:, a : self.n - b] for k, (a, b) in enumerate(self.ends)], axis=1
        )

    def junction_states(
        self, spline: ClampedBSpline, control_points: np.ndarray, times: np.ndarray
    ) -> np.ndarray:
        """(3, 2 F) junction rates [rad/s] and accelerations [rad/s^2], read off full control
        points (S, 3, n) at the start of the segment leaving each junction.
        """
        out = np.zeros((3, 2 * self.junctions))
        b1, b2 = (spline.basis_matrix(np.array([0.0]), k)[0] for k in (1, 2))
        for k in range(self.segments):
            j = self.junction[k]
            if j >= 0:
                out[:, 2 * j] = control_points[k] @ b1 / times[k]
                out[:, 2 * j + 1] = control_points[k] @ b2 / times[k] ** 2
        return out


def _end(P: Any, v: Any, a: Any, T: Any, b1: np.ndarray, b2: np.ndarray, i: list[int]) -> list[Any]:
    """The three control points [p_i0, p_i1, p_i2] of a fly-through end (module doc), with
    i the indices from the end inwards (0, 1, 2 or n-1, n-2, n-3).
    """
    p0 = P
    p1 = (v * T - b1[i[0]] * p0) / b1[i[1]]
    p2 = (a * T**2 - b2[i[0]] * p0 - b2[i[1]] * p1) / b2[i[2]]
    return [p0, p1, p2]


def assemble(
    layout: SegmentLayout,
    spline: ClampedBSpline,
    free: Any,
    states: Any,
    poses: list[Any],
    times: Any,
) -> list[Any]:
    """Full control points (3, n) of every segment, as CasADi expressions.

    Args:
        free: (3, sum free) free control points; states: (3, 2 F) junction (v, a) or None;
        poses: S + 1 columns (3, 1) of the task points [rad]; times: (S,) segment times [s].
    """
    n = layout.n
    b1 = [spline.basis_matrix(np.array([u]), 1)[0] for u in (0.0, 1.0)]
    b2 = [spline.basis_matrix(np.array([u]), 2)[0] for u in (0.0, 1.0)]
    out, col = [], 0
    for k, (left, right) in enumerate(layout.ends):
        T, nf = times[k], n - left - right
        mid = [free[:, col + c] for c in range(nf)]
        col += nf
        jl, jr = layout.junction[k], layout.junction[k + 1]
        if jl < 0:
            head = [poses[k]] * left
        else:
            head = _end(
                poses[k], states[:, 2 * jl], states[:, 2 * jl + 1], T, b1[0], b2[0], [0, 1, 2]
            )
        if jr < 0:
            tail = [poses[k + 1]] * right
        else:
            tail = _end(
                poses[k + 1],
                states[:, 2 * jr],
                states[:, 2 * jr + 1],
                T,
                b1[1],
                b2[1],
                [n - 1, n - 2, n - 3],
            )[::-1]
        out.append(ca.horzcat(*head, *mid, *tail))
    return out


def derived_points(layout: SegmentLayout, full: list[Any]) -> Any:
    """(3, D) the control points fixed by fly-through ends but not equal to a task point
    (p1, p2 at each such end): the ``hull`` group. Empty (3, 0) without fly-through points.
    """
    n, cols = layout.n, []
    for k, cp in enumerate(full):
        if layout.junction[k] >= 0:
            cols += [cp[:, 1], cp[:, 2]]
        if layout.junction[k + 1] >= 0:
            cols += [cp[:, n - 3], cp[:, n - 2]]
    return ca.horzcat(*cols) if cols else ca.MX(3, 0)
