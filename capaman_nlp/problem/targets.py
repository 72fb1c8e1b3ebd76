"""Platform-space targets of a problem (``platform_m``, ``start_m``, ``end_m``) as crank angles.

A target is a point P [m] of the platform centre in the base frame. It becomes crank
angles by :func:`~capaman_nlp.model.inverse.inverse_kinematics` within the problem's
crank box (``limits.alpha_deg``) and slider strokes (``geometry.stroke``). Any failure
becomes one :class:`~capaman_nlp.exceptions.UnreachablePoseError` (a ProblemError, so the
CLI exits 2) naming the target's dotted key, e.g. ``trajectory.waypoints.2.platform_m``
or ``trajectory.start_m``, and saying why: above the reachable height, no real solution,
or which crank or slider leaves which limit.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from ..exceptions import InverseKinematicsError, UnreachablePoseError
from ..model.inverse import inverse_kinematics
from .checks import vector
from .sections import MAX_LENGTH

__all__ = ["box_seeds", "resolve_platform_target"]


def box_seeds(alpha_limits: Any) -> np.ndarray:
    """(9, 3) crank poses [rad] spread over a crank box (3, 2) [rad]: its centre, then the
    8 points at 1/4 and 3/4 of each range. Fallback seeds where no known pose leads to the
    target (and the seeds of a ``start_m``, which has no known pose before it).
    """
    lim = np.asarray(alpha_limits, dtype=float).reshape(3, 2)
    lo, width = lim[:, 0], lim[:, 1] - lim[:, 0]
    fractions = [np.full(3, 0.5)] + [np.array(f) for f in itertools.product((0.25, 0.75), repeat=3)]
    return np.array([lo + f * width for f in fractions])


def resolve_platform_target(
    problem: Any, key: str, target_m: Any, seeds_rad: Any = None
) -> np.ndarray:
    """Crank angles (3,) [rad] that put the platform centre at ``target_m`` [m].

    Args:
        problem: a :class:`~capaman_nlp.problem.Problem`, or anything with
            ``model_parameters`` (13,), ``alpha_limits_rad`` (3, 2) [rad] and
            ``geometry.stroke`` (lo, hi) [m] (``Problem.__post_init__`` may pass ``self``).
        key: dotted key of the target, used in the error.
        target_m: the target [x, y, z] [m] as written in the problem file.
        seeds_rad: (3,) or (k, 3) known poses [rad] to start Newton from (the start and
            the waypoints before this one); None uses :func:`box_seeds` only. When the
            given seeds find no admissible solution, the box seeds are tried too.

    Raises:
        ProblemError: ``target_m`` is not three finite numbers within +-MAX_LENGTH m.
        UnreachablePoseError: with ``key``, the target and the reason of the first
            attempt (from the given seeds), when neither attempt finds an admissible pose.
    """
    target = vector(key, _plain(target_m), 3, low=-MAX_LENGTH, high=MAX_LENGTH, unit="m")
    limits, stroke = problem.alpha_limits_rad, problem.geometry.stroke
    fallback = box_seeds(limits)
    seeds = fallback if seeds_rad is None else np.atleast_2d(np.asarray(seeds_rad, dtype=float))
    try:
        return inverse_kinematics(problem, target, seeds, alpha_limits=limits, stroke=stroke)
    except InverseKinematicsError as exc:
        first = exc
    if seeds_rad is not None and first.kind != "height":
        try:
            return inverse_kinematics(problem, target, fallback, alpha_limits=limits, stroke=stroke)
        except InverseKinematicsError:
            pass
    where = {"alpha_limits": " (limits.alpha_deg)", "stroke": " (geometry.stroke)"}.get(
        first.kind, ""
    )
    raise UnreachablePoseError(key, list(target), f"unreachable{where}: {first.reason}") from first


def _plain(value: Any) -> Any:
    """A numpy array as a list (the checks take YAML data: lists of numbers)."""
    return value.tolist() if isinstance(value, np.ndarray) else value
