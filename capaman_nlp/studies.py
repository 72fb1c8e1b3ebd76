"""Parameter sweeps and epsilon-constraint Pareto fronts (``python -m capaman_nlp sweep``).

A study file (YAML; see ``problems/studies/``) names a base problem, a model and what to
vary, by the problem's own dotted keys::

    name: weights_simplex
    problem: ../capaman_prototype.yaml        # relative to the study file
    model: simplified
    vary:
      objective.weights: {simplex: 0.1}       # every (K1, K2, K3) >= 0 summing to 1, step 0.1
      masses.payload: {range: [0.0, 2.0, 5]}  # numpy.linspace(start, stop, count)
      limits.time.1: [0.3, 0.4, 0.5]          # an explicit list
    combine: grid                             # grid (cartesian product) or zip
    mode: weighted                            # or epsilon: minimise E s.t. J <= jerk, Tt <= time
    epsilon: {jerk: [100, 200], time: [0.3, 0.5]}   # rad/s^3, s (epsilon mode)
    start: initial                            # or ga: the GA's best for the base problem
    block: 11                                 # points per warm-start chain

Points are cut into fixed blocks; within a block each point starts from the previous
point's solution (its solved neighbour), the first from the base start. Blocks do not
depend on the number of workers, so 1, N processes or a Dask cluster give the same
table. Every finished point is written at once to ``<out>.partial/points/`` (keyed by
a hash of the study): an interrupted sweep resumes there without recomputing them.
When all are done, the table, figures and points replace ``<out>`` in one rename.
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import itertools
import json
import multiprocessing as mp
import os
import shutil
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from .exceptions import ProblemError
from .problem import Problem, load_problem, problem_from_dict

STUDY_KEYS = ("name", "problem", "model", "vary", "combine", "mode", "epsilon", "start", "block")
METRICS = ("f", "E", "Tt", "J")


def _values(key: str, spec: Any) -> list[Any]:
    """The values of one ``vary`` entry."""
    where = f"vary.{key}"
    if isinstance(spec, list) and spec:
        return list(spec)
    if isinstance(spec, dict) and len(spec) == 1:
        (kind, arg), = spec.items()
        if kind == "simplex":
            if key != "objective.weights" or not isinstance(arg, (int, float)) or not 0 < arg <= 1:
                raise ProblemError(where, spec, "simplex needs objective.weights and a step in (0, 1]")
            m = int(round(1.0 / arg))
            if abs(m * arg - 1.0) > 1e-9:
                raise ProblemError(where, spec, "the simplex step must divide 1")
            return [[round(i / m, 12), round(j / m, 12), round((m - i - j) / m, 12)]
                    for i in range(m + 1) for j in range(m + 1 - i)]
        if kind == "range":
            if (not isinstance(arg, list) or len(arg) != 3 or isinstance(arg[2], bool)
                    or not isinstance(arg[2], int) or arg[2] < 1):
                raise ProblemError(where, spec, "range needs [start, stop, count]")
            return [float(v) for v in np.linspace(float(arg[0]), float(arg[1]), arg[2])]
    raise ProblemError(where, spec, "must be a non-empty list, {range: [start, stop, count]} or {simplex: step}")


def load_study(path: str | Path) -> dict[str, Any]:
    """Read and validate a study file; returns the resolved study (problem as data)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ProblemError("<file>", str(path), f"cannot be read ({exc.__class__.__name__})") from None
    except yaml.YAMLError:
        raise ProblemError("<file>", str(path), "is not valid YAML") from None
    if not isinstance(data, dict):
        raise ProblemError("<file>", str(path), "must hold a mapping")
    if "problem" in data and isinstance(data["problem"], str):
        data = dict(data, problem=str((path.parent / data["problem"]).resolve()))
    data.setdefault("name", path.stem)
    return resolve_study(data)


def resolve_study(data: dict[str, Any]) -> dict[str, Any]:
    """Validate a study given as data; expand its points."""
    for k in data:
        if k not in STUDY_KEYS:
            raise ProblemError(f"study.{k}", data[k], f"unknown key (allowed: {', '.join(STUDY_KEYS)})")
    if "problem" not in data:
        raise ProblemError("study.problem", None, "missing required key")
    prob = data["problem"]
    base = prob if isinstance(prob, Problem) else (
        problem_from_dict(prob) if isinstance(prob, dict) else load_problem(prob))
    s = {"name": str(data.get("name", base.name)), "problem": base.to_dict(),
         "model": data.get("model", "complete"), "combine": data.get("combine", "grid"),
         "mode": data.get("mode", "weighted"), "start": data.get("start", "initial"),
         "block": data.get("block", 11), "vary": dict(data.get("vary") or {}),
         "epsilon": dict(data.get("epsilon") or {})}
    for key, allowed in (("model", ("simplified", "complete")), ("combine", ("grid", "zip")),
                         ("mode", ("weighted", "epsilon")), ("start", ("initial", "ga"))):
        if s[key] not in allowed:
            raise ProblemError(f"study.{key}", s[key], f"must be one of {allowed}")
    if isinstance(s["block"], bool) or not isinstance(s["block"], int) or s["block"] < 1:
        raise ProblemError("study.block", s["block"], "must be an integer >= 1")
    axes = {k: _values(k, v) for k, v in s["vary"].items()}
    if s["mode"] == "epsilon":
        for k, v in s["epsilon"].items():
            if k not in ("jerk", "time"):
                raise ProblemError(f"study.epsilon.{k}", v, "must be jerk or time")
            axes[f"epsilon.{k}"] = _values(f"epsilon.{k}", v)
        if not s["epsilon"]:
            raise ProblemError("study.epsilon", None, "epsilon mode needs jerk and/or time bounds")
    if not axes:
        raise ProblemError("study.vary", None, "nothing to vary")
    if s["combine"] == "zip":
        sizes = {len(v) for v in axes.values()}
        if len(sizes) != 1:
            raise ProblemError("study.combine", "zip", f"needs lists of one length, got {sorted(sizes)}")
        combos = list(zip(*axes.values()))
    else:
        combos = list(itertools.product(*axes.values()))
    s["points"] = [dict(zip(axes, c)) for c in combos]
    point_problem(base, s, s["points"][0])        # names a bad key or value before any solve
    s["hash"] = hashlib.sha256(json.dumps({k: s[k] for k in ("problem", "model", "mode", "start", "points")},
                                          sort_keys=True).encode()).hexdigest()[:16]
    return s


def point_problem(base: Problem, study: dict[str, Any], point: dict[str, Any]) -> tuple[Problem, float | None]:
    """(problem, jerk bound or None) of one point."""
    changes = {k: v for k, v in point.items() if not k.startswith("epsilon.")}
    jerk = None
    if study["mode"] == "epsilon":
        changes["objective.weights"] = [1.0, 0.0, 0.0]
        if "epsilon.time" in point:
            changes["limits.time.1"] = point["epsilon.time"]
        jerk = point.get("epsilon.jerk")
    return (base.replace(changes) if changes else base), jerk


def _row(index: int, point: dict[str, Any], sol: Any, wall: float, guess: str) -> dict[str, Any]:
    m = sol.optimal
    return {"index": index, "point": point, "status": sol.status, "ok": sol.ok,
            "f": m.f, "E": m.E, "Tt": m.Tt, "J": m.J, "iterations": sol.solver.get("iterations", 0),
            "active": sorted({c["name"] for c in sol.active_constraints}), "wall_s": wall, "start": guess,
            "control_points_rad": np.asarray(sol.control_points).tolist(), "travel_time": sol.travel_time}


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(f".tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


def run_block(study: dict[str, Any], indices: list[int], work: str, guess: Any = None) -> list[dict]:
    """Solve the points ``indices`` of ``study`` in order, each from its predecessor's
    solution; write each finished point to ``work/points/<index>.json`` (skipping those
    already there). Module-level so that process pools and Dask can call it."""
    from .solver import Planner
    base = problem_from_dict(study["problem"])
    planner = Planner(base, study["model"])
    folder = Path(work) / "points"
    rows, prev = [], guess
    for i in indices:
        path = folder / f"{i:05d}.json"
        if path.exists():
            row = json.loads(path.read_text())
        else:
            t = time.perf_counter()
            try:
                problem, jerk = point_problem(base, study, study["points"][i])
                sol = planner.solve(problem, guess=prev, jerk_max=jerk)
                row = _row(i, study["points"][i], sol, time.perf_counter() - t,
                           "neighbour" if prev is not guess else "base")
            except Exception as exc:             # a point that cannot be solved is a row, not a crash
                row = {"index": i, "point": study["points"][i],
                       "status": "invalid" if isinstance(exc, ProblemError) else "error", "ok": False,
                       **{k: float("nan") for k in METRICS}, "iterations": 0, "active": [],
                       "wall_s": time.perf_counter() - t, "start": "-", "error": str(exc)}
            _write_json(path, row)
        rows.append(row)
        if row.get("ok"):
            prev = (np.array(row["control_points_rad"]), row["travel_time"])
    return rows


def _base_guess(study: dict[str, Any]) -> Any:
    if study["start"] != "ga":
        return None
    from .plan import solve_with_planner
    _, sol = solve_with_planner(problem_from_dict(study["problem"]), study["model"], solver="ga")
    return (np.asarray(sol.control_points).tolist(), sol.travel_time)


def sweep(study: str | Path | dict[str, Any], *, workers: int = 1, out: str | Path | None = None,
          dask: Any = None, progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Run a study; returns its table (one dict per point, in point order).

    Args:
        study: a study file, or a study as data (see module doc).
        workers: local processes; dask: a ``distributed.Client`` or scheduler address.
        out: result folder (default ``results/<study name>/``); resumable while running.
    """
    if isinstance(study, (str, Path)):
        s = load_study(study)
    else:
        s = study if "hash" in study else resolve_study(study)    # resolved already, or data
    out = Path(out) if out else Path("results") / s["name"]
    work = out.parent / f"{out.name}.partial"
    stamp = work / "study.json"
    if not (stamp.exists() and json.loads(stamp.read_text()).get("hash") == s["hash"]):
        shutil.rmtree(work, ignore_errors=True)     # another study: never mix its points
        (work / "points").mkdir(parents=True)
        _write_json(stamp, {"hash": s["hash"], "name": s["name"]})
        done = out / "points"                        # a finished run of this same study
        if (out / "study.json").exists() and json.loads((out / "study.json").read_text()).get("hash") == s["hash"]:
            for f in done.glob("*.json"):
                shutil.copy2(f, work / "points" / f.name)
    n, b = len(s["points"]), s["block"]
    blocks = [list(range(k, min(k + b, n))) for k in range(0, n, b)]
    guess = _base_guess(s) if any(not (work / "points" / f"{i:05d}.json").exists() for i in range(n)) else None
    t0 = time.perf_counter()
    if dask is not None:
        client = dask
        if isinstance(dask, str):
            from distributed import Client
            client = Client(dask)
        futures = client.map(run_block, [s] * len(blocks), blocks, [str(work)] * len(blocks),
                             [guess] * len(blocks), pure=False)
        results = client.gather(futures)
    elif workers > 1:
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futs = [pool.submit(run_block, s, blk, str(work), guess) for blk in blocks]
            results = []
            for k, fu in enumerate(futs):
                results.append(fu.result())
                if progress:
                    progress(sum(len(r) for r in results), n)
    else:
        results = []
        for blk in blocks:
            results.append(run_block(s, blk, str(work), guess))
            if progress:
                progress(sum(len(r) for r in results), n)
    rows = sorted((r for res in results for r in res), key=lambda r: r["index"])
    mark_pareto(rows)
    from .study_results import write_study
    write_study(s, rows, out, work, time.perf_counter() - t0)
    shutil.rmtree(work, ignore_errors=True)
    return rows


def mark_pareto(rows: list[dict[str, Any]]) -> None:
    """Set ``pareto`` on every row: True when no other feasible point is at least as good
    in E, Tt and J and better in one."""
    pts = [(r["E"], r["Tt"], r["J"]) if r.get("ok") else None for r in rows]
    for r, a in zip(rows, pts):
        r["pareto"] = a is not None and not any(
            b is not None and all(x <= y for x, y in zip(b, a)) and any(x < y for x, y in zip(b, a))
            for b in pts)
