"""A study that executes its plans: ``execution.*`` keys (docs/studies.md#executing-the-plans).

A study file may name axes ``execution.<setting>`` (``execution.bandwidth``,
``execution.kp``, ``execution.control``, ``execution.noise_deg``, ...: the arguments of
:func:`capaman_nlp.sim.execute`), ``execution.perturb.<machine key>`` (one model error,
``execution.perturb.masses.payload``) or ``execution.perturb`` (a whole mapping of model
errors per value), and a section ``execution:`` of fixed settings. Each point's plan is
solved from its other keys, then executed with the point's settings; points that differ
only in ``execution.*`` keys share one plan, solved once.

This layer does not run simulations (the sim layer sits above it): the caller injects an
:class:`Executor` (``capaman_nlp.sim.StudyExecutor``; the command line passes it), which
checks the settings and runs one execution of a solution.
"""

from __future__ import annotations

import json
from typing import Any, Protocol

from ..exceptions import ProblemError
from ..problem import Problem
from ..records import Solution

PREFIX = "execution."
PERTURB = "execution.perturb"


class Executor(Protocol):
    """What a sweep needs to execute its plans (implemented by ``capaman_nlp.sim.StudyExecutor``).

    ``settings`` are {setting: value} as :func:`settings_of` builds them, ``perturb`` a
    mapping {machine key: value}. Both methods raise :class:`ProblemError` naming the
    study's key (``execution.kp``, ``execution.perturb.masses.payload``). An executor is
    sent to the sweep's worker processes: it must pickle.
    """

    def check(self, problem: Problem, settings: dict[str, Any]) -> None:
        """Refuse, without simulating, settings that ``run`` would refuse on ``problem``."""

    def run(self, solution: Solution, settings: dict[str, Any]) -> dict[str, Any]:
        """Execute ``solution``'s plan; the row's execution columns {name [unit]: value}."""


def executes(study: dict[str, Any]) -> bool:
    """Whether ``study`` executes its plans: an ``execution`` section or an ``execution.*`` axis."""
    return bool(study.get("execution")) or any(
        k.startswith(PREFIX) or k == PERTURB for k in study.get("vary", {})
    )


def is_execution_key(key: str) -> bool:
    """``execution.*``: a key of the execution, not of the plan's problem."""
    return key.startswith(PREFIX)


def plan_key(point: dict[str, Any]) -> str:
    """What a point's plan depends on: its keys outside ``execution.*``."""
    return json.dumps(
        {k: v for k, v in point.items() if not is_execution_key(k)}, sort_keys=True, default=str
    )


def plan_groups(study: dict[str, Any]) -> list[list[int]]:
    """The study's points grouped by plan, in order of first appearance: one solve each. A
    study that does not execute keeps one point per group (as sweeps always ran).
    """
    if not executes(study):
        return [[i] for i in range(len(study["points"]))]
    groups: dict[str, list[int]] = {}
    for i, point in enumerate(study["points"]):
        groups.setdefault(plan_key(point), []).append(i)
    return list(groups.values())


def _perturb_map(key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ProblemError(
            key, value, "must be a mapping of machine keys to values, e.g. {masses.payload: 0.5}"
        )
    return dict(value)


def settings_of(study: dict[str, Any], point: dict[str, Any]) -> dict[str, Any]:
    """The execution settings of ``point``: the study's ``execution`` section, then the
    point's ``execution.*`` values over it (``execution.perturb.KEY`` into ``perturb``).

    Raises:
        ProblemError: for a ``perturb`` that is not a mapping.
    """
    fixed = dict(study.get("execution") or {})
    perturb = _perturb_map("execution.perturb", fixed.pop("perturb")) if "perturb" in fixed else {}
    for k, v in point.items():
        if k == PERTURB:
            perturb.update(_perturb_map(k, v))
        elif k.startswith(PERTURB + "."):
            perturb[k[len(PERTURB) + 1 :]] = v
        elif is_execution_key(k):
            fixed[k[len(PREFIX) :]] = v
    return {**fixed, **({"perturb": perturb} if perturb else {})}


def need_executor(study: dict[str, Any], executor: Executor | None) -> None:
    """Refuse to run a study that executes its plans without an executor to do it."""
    if executor is None and executes(study):
        raise ProblemError(
            "study.execution",
            study.get("execution") or sorted(k for k in study["vary"] if is_execution_key(k)),
            "executing the plans needs the sim layer: "
            "sweep(study, executor=capaman_nlp.sim.StudyExecutor()) (the command line passes it)",
        )
