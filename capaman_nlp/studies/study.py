"""Study files: what to vary, how to combine it, and the problem of each point.

A study file (YAML; see ``problems/studies/`` and :mod:`.sweep`) names a base problem,
a model and what to vary, by the problem's own dotted keys. :func:`resolve_study`
validates it and expands its points; :func:`point_problem` turns one point into a
problem (and the epsilon bound on J, in epsilon mode).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..problem import Problem, load_problem, problem_from_dict
from ..problem.checks import file_name
from ..problem.yaml_safe import read_yaml
from ..transcription import build_nlp
from .executing import Executor, executes, is_execution_key, need_executor, settings_of
from .robustness import check_compare

MAX_POINTS = 10_000  # points of one study (each is a solve)
MIN_SIMPLEX_STEP = 0.01  # 5151 weight vectors
STUDY_KEYS = (
    "name",
    "problem",
    "model",
    "vary",
    "combine",
    "mode",
    "epsilon",
    "start",
    "block",
    "reference",
    "execution",
    "compare",
)
REFERENCES = ("base", "per-point")


def _values(key: str, spec: Any) -> list[Any]:
    """The values of one ``vary`` (or ``epsilon``) entry, at most ``MAX_POINTS`` of them."""
    where = f"study.vary.{key}" if not key.startswith("epsilon.") else f"study.{key}"
    if isinstance(spec, list) and spec:
        if len(spec) > MAX_POINTS:
            raise ProblemError(where, spec, f"has {len(spec)} values; at most {MAX_POINTS}")
        return list(spec)
    if isinstance(spec, dict) and len(spec) == 1:
        ((kind, arg),) = spec.items()
        if kind == "simplex":
            if (
                key != "objective.weights"
                or isinstance(arg, bool)
                or not isinstance(arg, (int, float))
                or not MIN_SIMPLEX_STEP <= arg <= 1
            ):
                raise ProblemError(
                    where,
                    spec,
                    f"simplex needs objective.weights and a step in [{MIN_SIMPLEX_STEP}, 1]",
                )
            m = int(round(1.0 / arg))
            if abs(m * arg - 1.0) > 1e-9:
                raise ProblemError(where, spec, "the simplex step must divide 1")
            # row by row, every other row backwards: consecutive points are neighbours on the
            # simplex (one step apart), so each point starts warm from the one before it
            return [
                [round(i / m, 12), round(j / m, 12), round((m - i - j) / m, 12)]
                for i in range(m + 1)
                for j in (range(m + 1 - i) if i % 2 == 0 else reversed(range(m + 1 - i)))
            ]
        if kind == "range":
            ok = (
                isinstance(arg, list)
                and len(arg) == 3
                and all(
                    not isinstance(v, bool) and isinstance(v, (int, float)) and np.isfinite(v)
                    for v in arg
                )
                and isinstance(arg[2], int)
                and 1 <= arg[2] <= MAX_POINTS
            )
            if not ok:
                raise ProblemError(
                    where,
                    spec,
                    f"range needs [start, stop, count], finite numbers, 1 <= count <= {MAX_POINTS}",
                )
            return [float(v) for v in np.linspace(float(arg[0]), float(arg[1]), arg[2])]
    raise ProblemError(
        where, spec, "must be a non-empty list, {range: [start, stop, count]} or {simplex: step}"
    )


def _section(key: str, value: Any) -> dict[str, Any]:
    """An optional mapping of the study file (``vary``, ``epsilon``) with string keys."""
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ProblemError(key, value, "must be a mapping of dotted keys to values")
    return dict(value)


def load_study(path: str | Path) -> dict[str, Any]:
    """Read and validate a study file; returns the resolved study (problem as data)."""
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ProblemError("<file>", str(path), "must hold a mapping")
    if "problem" in data and isinstance(data["problem"], str):
        beside = (path.parent / data["problem"]).resolve()  # relative to the study file,
        if beside.exists() or "/" in data["problem"]:  # or an installed problem's name
            data = dict(data, problem=str(beside))
    data.setdefault("name", path.stem)
    return resolve_study(data)


def resolve_study(data: dict[str, Any]) -> dict[str, Any]:
    """Validate a study given as data; expand its points."""
    for k in data:
        if k not in STUDY_KEYS:
            raise ProblemError(
                f"study.{k}", data[k], f"unknown key (allowed: {', '.join(STUDY_KEYS)})"
            )
    if "problem" not in data:
        raise ProblemError("study.problem", None, "missing required key")
    prob = data["problem"]
    base = (
        prob
        if isinstance(prob, Problem)
        else (problem_from_dict(prob) if isinstance(prob, dict) else load_problem(prob))
    )
    s = {
        "name": file_name("study.name", data.get("name", base.name)),
        "problem": base.to_dict(),
        "model": data.get("model", "complete"),
        "combine": data.get("combine", "grid"),
        "mode": data.get("mode", "weighted"),
        "start": data.get("start", "initial"),
        "block": data.get("block", 11),
        "vary": _section("study.vary", data.get("vary")),
        "epsilon": _section("study.epsilon", data.get("epsilon")),
        "execution": _section("study.execution", data.get("execution")),
    }
    s["reference"] = data.get("reference", "base")
    s["compare"] = check_compare(data.get("compare"), base)
    for key, allowed in (
        ("model", ("simplified", "complete")),
        ("combine", ("grid", "zip")),
        ("mode", ("weighted", "epsilon")),
        ("start", ("initial", "ga")),
        ("reference", REFERENCES),
    ):
        if not isinstance(s[key], str) or s[key] not in allowed:
            raise ProblemError(f"study.{key}", s[key], f"must be one of {allowed}")
    if (
        isinstance(s["block"], bool)
        or not isinstance(s["block"], int)
        or not 1 <= s["block"] <= MAX_POINTS
    ):
        raise ProblemError("study.block", s["block"], f"must be an integer in [1, {MAX_POINTS}]")
    axes = _axes(s)
    if not axes:
        raise ProblemError("study.vary", None, "nothing to vary")
    if s["combine"] == "zip":
        sizes = {len(v) for v in axes.values()}
        if len(sizes) != 1:
            raise ProblemError(
                "study.combine", "zip", f"needs lists of one length, got {sorted(sizes)}"
            )
        combos = list(zip(*axes.values()))
    else:
        count = math.prod(len(v) for v in axes.values())
        if count > MAX_POINTS:
            raise ProblemError(
                "study.vary",
                {k: len(v) for k, v in axes.items()},
                f"makes {count} points; at most {MAX_POINTS}",
            )
        combos = list(itertools.product(*axes.values()))
    s["points"] = [dict(zip(axes, c)) for c in combos]
    if s["reference"] == "base":  # every point is normalised by the base problem's E0, J0
        base = with_reference(base, s["model"])
        s["problem"] = base.to_dict()
    _check_values(base, s, axes)
    hashed = {k: s[k] for k in ("problem", "model", "mode", "start", "points", "reference")}
    for key in (
        "execution",
        "compare",
    ):  # only when set: the journals of other studies keep their hash
        if s[key]:
            hashed[key] = s[key]
    s["hash"] = hashlib.sha256(
        json.dumps(hashed, sort_keys=True, default=str).encode()
    ).hexdigest()[:16]
    return s


def _check_values(base: Problem, s: dict[str, Any], axes: dict[str, list[Any]]) -> None:
    """Check every swept value before any solve, each once: a value is set alone on the
    base problem (a 100 x 100 grid builds 200 problems, not 10 000). A value refused alone
    may still be valid beside the other keys of its points (``limits.time.0`` raised with
    ``limits.time.1``): only then are those points checked whole, and the first that fails
    is the error. A combination of values each valid alone that is invalid together is an
    ``invalid`` row of the table, found when its point is solved.

    Raises:
        ProblemError: naming the key, the value and the study point.
    """
    refused = set()
    for key, values in (
        (k, v) for k, v in axes.items() if not is_execution_key(k)
    ):  # the executor checks those
        for v in {json.dumps(v, sort_keys=True): v for v in values}.values():
            try:
                point_problem(base, s, {key: v})
            except ProblemError:
                refused.add((key, json.dumps(v, sort_keys=True)))
    if not refused:
        return
    for i, point in enumerate(s["points"]):
        if any((k, json.dumps(v, sort_keys=True)) in refused for k, v in point.items()):
            try:
                point_problem(base, s, point)
            except ProblemError as exc:
                raise ProblemError(exc.key, exc.value, f"{exc.reason} (study point {i})") from None


def _axes(s: dict[str, Any]) -> dict[str, list[Any]]:
    """The swept values of every ``vary`` key and, in epsilon mode, of the epsilon bounds."""
    axes = {k: _values(k, v) for k, v in s["vary"].items()}
    if s["mode"] == "epsilon":
        for k, v in s["epsilon"].items():
            if k not in ("jerk", "time"):
                raise ProblemError(f"study.epsilon.{k}", v, "must be jerk or time")
            axes[f"epsilon.{k}"] = _values(f"epsilon.{k}", v)
        for i, v in enumerate(axes.get("epsilon.jerk", [])):
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not (np.isfinite(v) and v > 0)
            ):
                raise ProblemError(f"study.epsilon.jerk.{i}", v, "must be a number > 0 (rad/s^3)")
        if not s["epsilon"]:
            raise ProblemError("study.epsilon", None, "epsilon mode needs jerk and/or time bounds")
    elif s["epsilon"]:
        raise ProblemError(
            "study.epsilon", s["epsilon"], "is only read in epsilon mode (mode: epsilon)"
        )
    return axes


def with_reference(problem: Problem, model: str) -> Problem:
    """``problem`` with ``objective.reference`` set to its own E0 [J] and J0 [rad/s^3] (those
    of its initial trajectory at T0) where not given, so that derived problems (a study's
    points, a sensitivity's perturbations) are all normalised by the same numbers.
    """
    given = problem.objective.reference or {}
    if {"energy", "jerk"} <= set(given):
        return problem
    E0, J0 = build_nlp(problem, model, hessian="limited-memory").reference()
    return problem.replace(
        {"objective.reference": {"energy": given.get("energy", E0), "jerk": given.get("jerk", J0)}}
    )


def point_problem(
    base: Problem, study: dict[str, Any], point: dict[str, Any]
) -> tuple[Problem, float | None]:
    """(problem, jerk bound or None) of one point
    (its ``execution.*`` keys are not the problem's).
    """
    changes = {
        k: v for k, v in point.items() if not k.startswith("epsilon.") and not is_execution_key(k)
    }
    jerk = None
    if study["mode"] == "epsilon":
        changes["objective.weights"] = [1.0, 0.0, 0.0]
        if "epsilon.time" in point:
            changes["limits.time.1"] = point["epsilon.time"]
        jerk = point.get("epsilon.jerk")
    return (base.replace(changes) if changes else base), jerk


def check_execution(study: dict[str, Any], executor: Executor | None) -> None:
    """Check every execution setting of ``study`` before any solve: the ``execution``
    section alone, then each distinct value of each ``execution.*`` axis beside it, on the
    base problem (as :func:`resolve_study` checks the problem's values). Settings
    refused there may still be valid on the problems of the points that hold them (a
    relative payload error where the points set a payload): only then are those points
    checked, each with its own settings on its own problem, and the first that fails is the
    error.

    Raises:
        ProblemError: naming the key (``execution.kp``, ``execution.perturb.masses.payload``)
            and the value (and the study point); for a study that executes without an
            ``executor``.
    """
    if not executes(study):
        return
    need_executor(study, executor)
    assert executor is not None
    base = problem_from_dict(study["problem"])
    checks: list[tuple[str | None, Any]] = [(None, None)]  # the section alone, then each axis value
    for key in (k for k in study["vary"] if is_execution_key(k)):
        values = {json.dumps(p[key], sort_keys=True, default=str): p[key] for p in study["points"]}
        checks += [(key, v) for v in values.values()]
    for key, value in checks:
        try:
            executor.check(base, settings_of(study, {} if key is None else {key: value}))
        except ProblemError:
            _check_points(study, executor, base, key, value)


def _check_points(
    study: dict[str, Any], executor: Executor, base: Problem, key: str | None, value: Any
) -> None:
    """Check the points that hold ``key`` = ``value`` (every point for the section)."""
    for i, point in enumerate(study["points"]):
        if key is None or json.dumps(point[key], sort_keys=True, default=str) == json.dumps(
            value, sort_keys=True, default=str
        ):
            try:
                problem = point_problem(base, study, point)[0]
            except ProblemError:
                continue  # an invalid point: its row says so
            try:
                executor.check(problem, settings_of(study, point))
            except ProblemError as exc:
                raise ProblemError(exc.key, exc.value, f"{exc.reason} (study point {i})") from None
