"""The problem's own pose check, through the model's closed-form kinematics."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import ProblemError, UnreachablePoseError
from ..model.kinematics import pose_function


def pose_check(problem: Any, alpha: np.ndarray, key: str, strokes: bool = True) -> None:
    """Raise if the pose at ``alpha`` (3,) [rad] does not exist, or (``strokes``) if its
    slider strokes leave ``geometry.stroke``.

    ``problem`` is a :class:`~capaman_nlp.problem.Problem` (or anything with
    ``model_parameters`` and ``geometry.stroke``). A problem file whose start or end stroke
    is out of range still loads (the pose exists); ``inspect`` warns and the solve reports
    the plan infeasible.

    Raises:
        UnreachablePoseError: the direct kinematics has no real solution (tilt or yaw).
        ProblemError: the pose exists but a slider stroke is outside ``geometry.stroke``.
    """
    _, _, s, reach = pose_function()(np.asarray(alpha, dtype=float), problem.model_parameters)
    reach = np.array(reach).ravel()
    value = [round(float(np.degrees(x)), 6) for x in alpha]
    if not np.all(reach > 0.0):
        raise UnreachablePoseError(
            key,
            value,
            "the direct kinematics has no real solution "
            "(the platform cannot close the three legs there)",
        )
    s = np.array(s).ravel()
    lo, hi = problem.geometry.stroke
    if strokes and (np.any(s < lo) or np.any(s > hi)):
        raise ProblemError(
            key,
            value,
            f"slider strokes {np.round(s, 6).tolist()} m leave geometry.stroke = [{lo}, {hi}]",
        )
