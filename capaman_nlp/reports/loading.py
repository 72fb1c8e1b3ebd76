"""Reading a result folder back: ``solution.json`` -> a validated :class:`Solution`.

The file is treated like a problem file: every key is checked and a tampered or broken
file raises one :class:`~capaman_nlp.exceptions.ProblemError` naming the key (``replay``
turns it into one exit-2 line). A file whose content no longer matches the ``digest``
written into it (:mod:`.digest`) was edited after it was written and is refused the same
way, after every key has been checked. ``solution_dict(load_solution(d))`` equals the saved
``solution.json``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ..exceptions import ProblemError
from ..model.bspline import ClampedBSpline
from ..model.dynamics import MODELS
from ..problem import problem_from_dict
from ..problem.sections import MAX_TIME
from ..records import (
    ActiveConstraint,
    GAHistory,
    GAInfo,
    IpoptInfo,
    IpoptPass,
    LPInfo,
    Metrics,
    Solution,
    SolverInfo,
    Stage,
    StartRecord,
    Status,
    Verification,
)
from .digest import KEY, content_digest

MAX_SOLUTION_BYTES = 64 << 20
R = TypeVar("R")
REQUIRED = (
    "problem",
    "model",
    "status",
    "solver",
    "knots",
    "degree",
    "travel_time",
    "initial",
    "optimal",
    "verification",
    "active_constraints",
    KEY,
)


def _num(key: str, v: Any) -> float:
    if v is None:  # strict JSON writes nan/inf as null
        return float("nan")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ProblemError(key, v, "must be a number")
    return float(v)


def _record(cls: type[R], key: str, data: Any, convert: dict[str, Any] | None = None) -> R:
    """A dataclass record from a mapping: required fields present, unknown keys refused."""
    if not isinstance(data, dict):
        raise ProblemError(key, data, "must be a mapping")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for k in data:
        if k not in fields:
            raise ProblemError(f"{key}.{k}", data[k], "unknown key")
    kw = {}
    for name, f in fields.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ProblemError(f"{key}.{name}", None, "missing required key")
            continue
        v = data[name]
        conv = (convert or {}).get(name)
        kw[name] = conv(f"{key}.{name}", v) if conv else v
    try:
        return cls(**kw)
    except (TypeError, ValueError) as exc:
        raise ProblemError(key, data, str(exc)) from None


def _status(key: str, v: Any) -> Status:
    try:
        return Status(v)
    except ValueError:
        raise ProblemError(key, v, f"must be one of {[s.value for s in Status]}") from None


def _matrix(key: str, v: Any, rows: int, cols: int) -> np.ndarray:
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(key, v, f"must be {rows} rows of {cols} numbers") from None
    if a.shape != (rows, cols) or not np.all(np.isfinite(a)):
        raise ProblemError(key, v, f"must be {rows} rows of {cols} finite numbers")
    return a


def _metrics(key: str, v: Any) -> Metrics:
    return _record(Metrics, key, v, {k: _num for k in ("f", "E", "Tt", "J")})


def _solver(key: str, v: Any) -> SolverInfo:
    name = v.get("name") if isinstance(v, dict) else None
    if name == "ipopt":
        passes = lambda k, p: [  # noqa: E731
            _record(IpoptPass, f"{k}.{i}", x) for i, x in enumerate(_list(k, p))
        ]
        return _record(IpoptInfo, key, v, {"passes": passes, "objective_nlp": _num})
    if name == "ga":
        return _record(GAInfo, key, v, {"best_violation": _num})
    if name == "lp":
        return _record(LPInfo, key, v, {"lower_bound_s": _num})
    if name == "precheck":  # proven infeasible before any solve
        return _record(SolverInfo, key, v)
    raise ProblemError(f"{key}.name", name, "must be 'ipopt', 'lp', 'ga' or 'precheck'")


def _list(key: str, v: Any) -> list[Any]:
    if not isinstance(v, list):
        raise ProblemError(key, v, "must be a list")
    return v


def read_solution_json(path: Path) -> dict[str, Any]:
    """The parsed ``solution.json`` (a mapping), or ProblemError for the file."""
    try:
        if not path.is_file():
            raise OSError
        if path.stat().st_size > MAX_SOLUTION_BYTES:
            raise ProblemError("<file>", str(path), f"is larger than {MAX_SOLUTION_BYTES} bytes")
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        raise ProblemError("<file>", str(path), "is not a readable solution.json") from None
    if not isinstance(data, dict):
        raise ProblemError("<file>", str(path), "must hold a JSON object")
    return data


def load_solution(path: str | Path) -> Solution:
    """A :class:`Solution` from a result folder or its ``solution.json``, fully validated."""
    p = Path(path)
    p = p / "solution.json" if p.is_dir() else p
    d = read_solution_json(p)
    for k in REQUIRED:
        if k not in d:
            raise ProblemError(k, None, f"missing required key of {p}")
    try:
        problem = problem_from_dict(d["problem"])
    except ProblemError as exc:
        raise ProblemError(f"problem.{exc.key}", exc.value, exc.reason) from None
    if d["model"] not in MODELS:
        raise ProblemError("model", d["model"], f"must be one of {MODELS}")
    n, deg = problem.trajectory.control_points, problem.trajectory.degree
    if d["degree"] != deg:
        raise ProblemError("degree", d["degree"], f"must equal problem.trajectory.degree = {deg}")
    cp, seg_times = _plan(problem, d, n)
    knots = _matrix("knots", [d["knots"]], 1, n + deg + 1)[0]
    if not np.allclose(knots, ClampedBSpline(n, deg).knots, rtol=0.0, atol=1e-12):
        raise ProblemError(
            "knots", d["knots"], f"must be the clamped uniform knots of n = {n}, degree = {deg}"
        )
    Tt = _num("travel_time", d["travel_time"])
    if not 0 < Tt <= MAX_TIME:
        raise ProblemError("travel_time", d["travel_time"], f"must be in (0, {MAX_TIME:g}] s")
    stages = [
        _record(Stage, f"stages.{i}", x, {"status": _status})
        for i, x in enumerate(_list("stages", d.get("stages", [])))
    ]
    multistart = None
    if "multistart" in d:
        multistart = [
            _record(StartRecord, f"multistart.{i}", x, {"status": _status})
            for i, x in enumerate(_list("multistart", d["multistart"]))
        ]
    sol = Solution(
        problem=problem,
        model=d["model"],
        status=_status("status", d["status"]),
        solver=_solver("solver", d["solver"]),
        control_points=cp,
        travel_time=Tt,
        knots=knots,
        degree=deg,
        initial=_metrics("initial", d["initial"]),
        optimal=_metrics("optimal", d["optimal"]),
        verification=_record(Verification, "verification", d["verification"]),
        active_constraints=[
            _record(ActiveConstraint, f"active_constraints.{i}", x)
            for i, x in enumerate(_list("active_constraints", d["active_constraints"]))
        ],
        stages=stages,
        ga=_record(GAHistory, "ga", d["ga"]) if "ga" in d else None,
        kept=d.get("kept"),
        multistart=multistart,
        segment_times=seg_times,
    )
    if d[KEY] != content_digest(d):
        raise ProblemError(
            KEY,
            d[KEY],
            f"does not match the content of {p}: the file was edited after "
            "it was written (solve again, or undo the edit)",
        )
    return sol


def _plan(problem: Any, d: dict[str, Any], n: int) -> tuple[np.ndarray, np.ndarray | None]:
    """(control points, segment times or None): a single move's top-level
    ``control_points_rad`` (3, n), or a task's ``segments`` (S of them, each (3, n) and a time).
    """
    if not problem.is_task:
        if "control_points_rad" not in d:
            raise ProblemError("control_points_rad", None, "missing required key")
        return _matrix("control_points_rad", d["control_points_rad"], 3, n), None
    segs = _list("segments", d.get("segments"))
    if len(segs) != problem.segments:
        raise ProblemError(
            "segments", f"<{len(segs)} segments>", f"the task has {problem.segments}"
        )
    if "control_points_rad" in d:
        raise ProblemError(
            "control_points_rad", "<given>", "a task's control points are in segments"
        )
    cps, times = [], []
    for k, s in enumerate(segs):
        if not isinstance(s, dict) or set(s) != {
            "control_points_rad",
            "knots",
            "degree",
            "travel_time",
        }:
            raise ProblemError(
                f"segments.{k}",
                s,
                "must be a mapping of control_points_rad, knots, degree, travel_time",
            )
        if s["degree"] != d["degree"] or s["knots"] != d["knots"]:
            raise ProblemError(
                f"segments.{k}.knots", s["knots"], "must equal the plan's knots and degree"
            )
        cps.append(_matrix(f"segments.{k}.control_points_rad", s.get("control_points_rad"), 3, n))
        T = _num(f"segments.{k}.travel_time", s.get("travel_time"))
        if not 0 < T <= MAX_TIME:
            raise ProblemError(f"segments.{k}.travel_time", T, f"must be in (0, {MAX_TIME:g}] s")
        times.append(T)
    total = sum(times) + problem.dwell_time
    if abs(total - _num("travel_time", d["travel_time"])) > 1e-9 * max(total, 1.0):
        raise ProblemError(
            "travel_time",
            d["travel_time"],
            f"must be the segments' times plus the dwells, {total:.12g} s",
        )
    if "cycle" in d and d["cycle"] is not problem.trajectory.cycle:
        raise ProblemError(
            "cycle",
            d["cycle"],
            f"must be {problem.trajectory.cycle} (the problem's trajectory.cycle)",
        )
    return np.array(cps), np.array(times)
