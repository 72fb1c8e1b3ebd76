"""The price of robustness in a study (``compare: nominal``).

A study of a robust problem (one with ``scenarios``) may set ``compare: nominal``: each
point's robust plan is then set beside the plan for its nominal machine alone, the same
point with its scenarios removed (``Problem.nominal``), solved from the same start. The
nominal plan is checked on the point's every machine on the 1 kHz grid, so the row
shows what robustness costs (f* and Tt* of both plans) and what it buys (the limits the
nominal plan breaks, scenario by scenario). Both plans share the base problem's
normalisers E0, J0 (``reference: base``), so their f* compare.
"""

from __future__ import annotations

import threading
from typing import Any

from ..exceptions import ProblemError
from ..planning.planner import Planner
from ..problem import Problem
from ..records import Solution

COMPARES = ("nominal",)
_PLANNERS = threading.local()


def check_compare(value: Any, base: Problem) -> str | None:
    """The study's ``compare`` (None when not given), refused unless the base problem is robust."""
    if value is None:
        return None
    if value not in COMPARES:
        raise ProblemError("study.compare", value, f"must be one of {COMPARES}")
    if not base.is_robust:
        raise ProblemError(
            "study.compare",
            value,
            "compares a robust plan with the nominal one: the base problem "
            "needs a scenarios section",
        )
    return str(value)


def _nominal_planner(key: str, problem: Problem, model: str) -> Planner:
    """The planner of the nominal problems of a study, one per thread (as the study's own)."""
    held = getattr(_PLANNERS, "held", None)
    if held is None or held[0] != key:
        _PLANNERS.held = held = (key, Planner(problem, model))
    return held[1]


def nominal_columns(
    robust: Planner, problem: Problem, model: str, key: str, guess: Any
) -> dict[str, Any]:
    """The ``nominal`` record of a row: the nominal plan's status, f, E [J], Tt [s], J
    [rad/s^3], and on the point's machines (``robust``: the study's planner) the checks it
    fails (``violations``: "scenario: check, ..." per failing machine) and its largest
    torque excess [N m].
    """
    nominal = problem.nominal()
    sol = _nominal_planner(key, nominal, model).solve(nominal, guess=guess)
    m = sol.optimal
    out: dict[str, Any] = {"status": sol.status.value, "f": m.f, "E": m.E, "Tt": m.Tt, "J": m.J}
    if not sol.ok:
        return {**out, "violations": [], "torque_excess_Nm": float("nan")}
    checked = _on_every_machine(robust, problem, sol)
    scen = checked.verification.scenarios
    return {
        **out,
        "violations": [f"{c['name']}: {', '.join(c['violated'])}" for c in scen if c["violated"]],
        "torque_excess_Nm": max(max(c["worst"]["torque_Nm"]) for c in scen),
    }


def _on_every_machine(robust: Planner, problem: Problem, sol: Solution) -> Solution:
    """``sol``'s plan verified on every machine of the robust ``problem``."""
    times = sol.segment_times if sol.segment_times is not None else sol.travel_time
    return robust.as_solution(problem, sol.control_points, times, sol.status, sol.solver)
