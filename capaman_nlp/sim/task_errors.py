"""Tracking at a task's points and over its dwells, cycle by cycle (docs/execution.md#metrics).

Point j of the plan is reached at t = c T + a_j in cycle c + 1 (T the cycle, a_j the plan's
arrival at j, :attr:`Timeline.arrivals`); its error is the run's at the nearest step,
k = round(t / h). A dwell of w_j > 0 s at point j spans the steps k .. round((t + w_j) / h).
A single move has two points (start and end) and no dwell. The start of a later cycle is the
end of the one before it, so it is reported once.
"""

from __future__ import annotations

import numpy as np

from ..model.timeline import Timeline
from .execution_record import DwellError, PointError, leg


def task_errors(
    path: Timeline,
    cycles: int,
    h: float,  # s, the run's step
    err_deg: np.ndarray,  # (3, K + 1) deg, crank errors alpha - alpha_ref
    err_mm: np.ndarray,  # (K + 1,) mm, platform position errors |P - P_ref|
) -> tuple[tuple[PointError, ...], tuple[DwellError, ...]]:
    """The errors at each point of the plan reached in each cycle (the step nearest to it)
    and over each dwell (module doc).
    """
    points, dwells = [], []
    for c in range(cycles):
        for j, (arrive, w) in enumerate(zip(path.arrivals, path.dwells)):
            t = c * path.total + float(arrive)
            k = int(round(t / h))
            if c == 0 or j > 0:
                points.append(
                    PointError(
                        point=j,
                        cycle=c + 1,
                        t=t,
                        alpha_error_deg=leg(np.abs(err_deg[:, k])),
                        platform_error_mm=float(err_mm[k]),
                    )
                )
            if w > 0:
                k1 = int(round((t + w) / h))
                dwells.append(
                    DwellError(
                        point=j,
                        cycle=c + 1,
                        start=t,
                        end=t + float(w),
                        alpha_max_deg=leg(np.abs(err_deg[:, k : k1 + 1]).max(axis=1)),
                        platform_max_mm=float(err_mm[k : k1 + 1].max()),
                        platform_end_mm=float(err_mm[k1]),
                    )
                )
    return tuple(points), tuple(dwells)
