"""A task's motion on one time axis: segments (clamped B-splines, each on its own
u = (t - t_k) / T_k) and rests at the points between them.

Timeline: point 0 at t = 0; point j is reached at a_j = sum_{k<j} (T_k + w_k) and left
at a_j + w_j, where w_j is its dwell [s]; segment k runs from a_k + w_k for T_k. A single
move is one segment with no dwell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bspline import ClampedBSpline, evaluate, spline_of


def segment_starts(times: np.ndarray, dwells: np.ndarray) -> np.ndarray:
    """(S,) start times [s] of segments of ``times`` (S,) [s] with ``dwells`` (S + 1,) [s]
    at the points: a_k + w_k, a_k = sum_{j<k} (T_j + w_j) (module doc).
    """
    times, dwells = np.asarray(times, dtype=float), np.asarray(dwells, dtype=float)
    return np.concatenate([[0.0], np.cumsum(times + dwells[:-1])])[:-1] + dwells[:-1]


@dataclass(frozen=True)
class Timeline:
    """Segments (S, 3, n) [rad] with times (S,) [s] and dwells (S + 1,) [s] at the points."""

    control_points: np.ndarray
    times: np.ndarray
    dwells: np.ndarray
    degree: int = 3

    @classmethod
    def of(
        cls,
        control_points: np.ndarray,
        travel_time: float | np.ndarray,
        degree: int = 3,
        dwells: np.ndarray | None = None,
    ) -> Timeline:
        """A path from a single move's (3, n) and Tt, or a task's (S, 3, n) and (S,) times."""
        cp = np.asarray(control_points, dtype=float)
        if cp.ndim == 2:
            cp = cp[None]
        T = np.atleast_1d(np.asarray(travel_time, dtype=float))
        w = np.zeros(len(T) + 1) if dwells is None else np.asarray(dwells, dtype=float)
        return cls(control_points=cp, times=T, dwells=w, degree=degree)

    @property
    def spline(self) -> ClampedBSpline:
        """The basis every segment uses."""
        return spline_of(self.control_points.shape[2], self.degree)

    @property
    def arrivals(self) -> np.ndarray:
        """(S + 1,) times [s] at which the path reaches its points (0 for the start)."""
        return np.concatenate([[0.0], np.cumsum(self.times + self.dwells[:-1])])

    @property
    def starts(self) -> np.ndarray:
        """(S,) times [s] at which the segments start (after the dwell at their first point)."""
        return segment_starts(self.times, self.dwells)

    @property
    def total(self) -> float:
        """The whole time [s]: motion and dwells."""
        return float(self.times.sum() + self.dwells.sum())

    def states(self, t: np.ndarray) -> list[np.ndarray]:
        """[alpha, alpha', alpha'', alpha'''] (3, N) each at times ``t`` (N,) [s]; at rest
        during a dwell. A time on a junction belongs to the segment that ends there.
        """
        t = np.asarray(t, dtype=float)
        out = [np.zeros((3, len(t))) for _ in range(4)]
        arr, spline = self.arrivals, self.spline
        done = np.zeros(len(t), dtype=bool)
        for k, (T, t0) in enumerate(zip(self.times, self.starts)):
            mask = ~done & (t <= t0 + T) & (t >= t0 - 1e-12 * max(1.0, t0))
            if k == 0:
                mask |= ~done & (t < t0)
            local = np.clip(t[mask] - t0, 0.0, T)
            for q, v in zip(out, evaluate(spline, self.control_points[k], T, local)):
                q[:, mask] = v
            done |= mask
        rest = ~done  # dwells, and t beyond the end: the last pose
        if rest.any():
            idx = np.searchsorted(arr, t[rest], side="right") - 1
            poses = np.array(
                [
                    self.control_points[min(j, len(self.times) - 1)][
                        :, 0 if j < len(self.times) else -1
                    ]
                    for j in idx
                ]
            ).T
            out[0][:, rest] = poses
        return out

    def ends(self, k: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """States [alpha, alpha', alpha''] (3,) each at the start and at the end of segment k."""
        a = evaluate(
            self.spline, self.control_points[k], self.times[k], np.array([0.0, self.times[k]])
        )[:3]
        return [x[:, 0] for x in a], [x[:, 1] for x in a]
