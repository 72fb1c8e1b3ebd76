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
    execution: {settle: 0.2}                  # optional: execute each plan (docs/studies.md)

With ``execution.*`` keys (:mod:`.executing`) each point's plan is also executed in MuJoCo
by an injected executor, and the points of one plan (differing only in ``execution.*``
keys) share one solve, in one block. Points are cut into fixed blocks; within a block each
point starts from the previous point's solution (its solved neighbour), the first from the
base start. Blocks do not depend on the number of workers, so 1, N processes or a Dask
cluster give the same table. Every finished point is written at once to
``<out>.partial/points/`` (keyed by a hash of the study): an interrupted sweep resumes there
without recomputing them. When all are done, the table, figures and points replace ``<out>``
in one rename.
"""

from __future__ import annotations

import json
import shutil
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..planning.planner import Planner
from ..planning.solving import solve_with_planner
from ..problem import problem_from_dict
from ..records import IpoptInfo, Solution, Status
from ..reports.output import output_lock
from ..reports.plot_worker import PlotWorker
from ..reports.safety import MARKERS, check_target
from ..reports.study_files import StudyRow, write_study
from .executing import Executor, executes, need_executor, plan_groups, plan_key, settings_of
from .journal import (
    METRICS,
    is_row_of,
    journal_folder,
    journaled,
    read_json,
    write_json,
)
from .parallel import run_blocks
from .robustness import nominal_columns
from .study import check_execution, load_study, point_problem, resolve_study


def _row(
    index: int, point: dict[str, Any], sol: Solution, wall: float, guess: str
) -> dict[str, Any]:
    m = sol.optimal
    iters = sol.solver.iterations if isinstance(sol.solver, IpoptInfo) else 0
    return {
        "index": index,
        "point": point,
        "status": sol.status.value,
        "ok": sol.ok,
        "f": m.f,
        "E": m.E,
        "Tt": m.Tt,
        "J": m.J,
        "iterations": iters,
        "active": sorted({c.name for c in sol.active_constraints}),
        "wall_s": wall,
        "start": guess,
        "control_points_rad": np.asarray(sol.control_points).tolist(),
        "travel_time": sol.travel_time,
        **({} if sol.segment_times is None else {"segment_times": sol.segment_times.tolist()}),
        **_motor_columns(sol),
    }


def _motor_columns(sol: Solution) -> dict[str, float]:
    """With motors: the plan's net supply energy [J], its absolute mechanical work [J] and peak
    current [A], whatever E the objective counted (so plans for different E compare).
    """
    split, peaks = sol.verification.energy_split, sol.verification.motor_peaks
    if split is None:
        return {}
    return {
        "E_supply": split["supply"],
        "E_mech_abs": split["mechanical_absolute"],
        "I_peak": peaks.get("current_A", float("nan")),
    }


def run_block(
    study: dict[str, Any],
    indices: list[int],
    work: str,
    guess: Any = None,
    on_point: Callable[[], None] | None = None,
    executor: Executor | None = None,
) -> list[dict[str, Any]]:
    """Solve the points ``indices`` of ``study`` in order, each from its predecessor's
    solution; write each finished point to ``work/points/<index>.json`` (skipping those
    already there). Consecutive points of one plan (differing only in ``execution.*`` keys)
    share one solve, and ``executor`` executes each of them (:mod:`.executing`).
    Module-level so that process pools and Dask can call it.
    """
    need_executor(study, executor)
    base, planner = _planner(study)
    folder = Path(work) / "points"
    executed = executes(study)
    rows, prev = [], guess
    plan: _Plan | None = None
    for i in indices:
        point = study["points"][i]
        path = folder / f"{i:05d}.json"
        row = journaled(path, i, point, executed) if path.exists() else None
        if row is None:
            t = time.perf_counter()
            if plan is None or plan.key != plan_key(point):
                plan = _solve(
                    planner,
                    base,
                    study,
                    i,
                    prev,
                    "neighbour" if prev is not guess else "base",
                )
            row = plan.row(i, point)
            if executor is not None and executed and row["ok"]:
                assert plan.solution is not None
                row.update(_execute(executor, settings_of(study, point), plan.solution))
            # this point's solve (if it solved) and execution
            row["wall_s"] = time.perf_counter() - t
            write_json(path, row)
        rows.append(row)
        if on_point is not None:
            on_point()
        if row.get("ok"):
            prev = (np.array(row["control_points_rad"]), _times(row))
    return rows


@dataclass
class _Plan:
    """One solve of a block: the plan of the points whose :func:`plan_key` is ``key``,
    solved for point ``index`` (``solution``, or the ``error`` its solve raised).
    """

    key: str
    index: int
    start: str
    wall: float
    solution: Solution | None = None
    error: Exception | None = None
    compared: dict[str, Any] | None = None  # ``nominal``: the nominal plan beside it (.robustness)

    def row(self, i: int, point: dict[str, Any]) -> dict[str, Any]:
        """The journal row of point ``i`` on this plan (before its execution)."""
        start = self.start if i == self.index else f"plan of #{self.index}"
        if self.solution is not None:
            return {**_row(i, point, self.solution, self.wall, start), **(self.compared or {})}
        status = Status.INVALID if isinstance(self.error, ProblemError) else Status.ERROR
        return {
            "index": i,
            "point": point,
            "status": status.value,
            "ok": False,
            **{k: float("nan") for k in METRICS},
            "iterations": 0,
            "active": [],
            "wall_s": self.wall,
            "start": "-",
            "error": str(self.error),
        }


def _solve(
    planner: Planner,
    base: Any,
    study: dict[str, Any],
    i: int,
    prev: Any,
    start: str,
) -> _Plan:
    """The plan of point ``i``, warm-started from ``prev`` (the planner adds its multipliers
    where ``prev`` is its last solution, pinned alike: :meth:`Planner._warm_start`); a point
    that cannot be solved is a row (its error), not a crash.
    """
    t = time.perf_counter()
    point = study["points"][i]
    try:
        problem, jerk = point_problem(base, study, point)
        sol = planner.solve(problem, guess=prev, jerk_max=jerk)
        compared = (
            {"nominal": nominal_columns(planner, problem, study["model"], study["hash"], prev)}
            if study.get("compare") == "nominal"
            else {}
        )
    except Exception as exc:
        return _Plan(plan_key(point), i, start, time.perf_counter() - t, error=exc)
    return _Plan(
        plan_key(point),
        i,
        start,
        time.perf_counter() - t,
        solution=sol,
        compared=compared,
    )


def _execute(executor: Executor, settings: dict[str, Any], sol: Solution) -> dict[str, Any]:
    """The row's ``execution`` columns; an execution that fails is its ``execution_error``."""
    try:
        return {"execution": executor.run(sol, settings)}
    except Exception as exc:
        return {
            "execution_error": str(exc)
            if isinstance(exc, ProblemError)
            else f"{type(exc).__name__}: {exc}"
        }


_PLANNERS = threading.local()


def _planner(study: dict[str, Any]) -> tuple[Any, Planner]:
    """(base problem, planner) of ``study``, built once per thread: the blocks that one
    thread (of a pool process, a Dask worker or this process) runs one after another share
    it. A block's first point starts from the base guess, never from the planner's last
    solution, so sharing changes no number. Per thread, because a threaded Dask worker runs
    blocks at once, and one planner's CasADi memory and warm start are not for two callers.
    """
    key = f"{study['hash']}/{study['model']}"
    held = getattr(_PLANNERS, "held", None)
    if held is None or held[0] != key:  # one study at a time: do not hold old NLPs
        base = problem_from_dict(study["problem"])
        _PLANNERS.held = held = (key, base, Planner(base, study["model"]))
    return held[1], held[2]


def _base_guess(study: dict[str, Any]) -> Any:
    if study["start"] != "ga":
        return None
    _, sol = solve_with_planner(problem_from_dict(study["problem"]), study["model"], solver="ga")
    cp, times = sol.plan
    return (np.asarray(cp).tolist(), np.asarray(times).tolist())


def _times(row: dict[str, Any]) -> Any:
    """A journal row's plan times: Tt [s] of a move, the segment times (S,) [s] of a task."""
    return np.array(row["segment_times"]) if "segment_times" in row else row["travel_time"]


def sweep(
    study: str | Path | dict[str, Any],
    *,
    workers: int = 1,
    out: str | Path | None = None,
    dask: Any = None,
    progress: Callable[[int, int], None] | None = None,
    worker_timeout: float = 60.0,
    plots: bool = True,
    fresh: bool = False,
    executor: Executor | None = None,
) -> list[StudyRow]:
    """Run a study; returns its points in order (:class:`~capaman_nlp.reports.study_files.StudyRow`:
    the journal record, and ``.to_row()`` the flat ``table.csv`` row).

    Args:
        study: a study file, or a study as data (see module doc).
        workers: local processes; dask: a ``distributed.Client`` or scheduler address.
        out: result folder (default ``results/<study name>/``); resumable while running.
        worker_timeout: [s] how long a Dask sweep waits with no worker at all before it
            gives up (SolverError "no_workers"; the finished points stay journaled).
        plots: draw the figures, in a forked process that imports matplotlib meanwhile
            (local sweeps; a Dask sweep draws them here at the end).
        fresh: solve every point: drop this study's journal and ignore the points of an
            earlier run in ``out`` (by default both are reused, and the summary counts them).
        executor: runs the executions of a study with ``execution.*`` keys
            (``capaman_nlp.sim.StudyExecutor()``; :mod:`.executing`); their settings are
            checked before anything runs.
    """
    if isinstance(study, (str, Path)):
        s = load_study(study)
    else:
        s = study if "hash" in study else resolve_study(study)  # resolved already, or data
    check_execution(s, executor)
    # absolute: Dask workers may run in another directory
    out = check_target(Path(out) if out else Path("results") / s["name"], MARKERS["sweep"])
    with output_lock(out):
        if fresh:
            shutil.rmtree(out.parent / f"{out.name}.partial", ignore_errors=True)
        return _sweep_into(s, out, workers, dask, progress, worker_timeout, plots, fresh, executor)


def _sweep_into(
    s: dict[str, Any],
    out: Path,
    workers: int,
    dask: Any,
    progress: Callable[[int, int], None] | None,
    worker_timeout: float,
    plots: bool,
    fresh: bool = False,
    executor: Executor | None = None,
) -> list[StudyRow]:
    """:func:`sweep` of the resolved study ``s`` into ``out``, whose lock this process holds."""
    work = journal_folder(s, out, reuse_finished=not fresh)
    n, b = len(s["points"]), s["block"]
    # a block: ``block`` plans, each one point or all the points executing it
    groups = plan_groups(s)
    blocks = [[i for g in groups[k : k + b] for i in g] for k in range(0, len(groups), b)]
    executed = executes(s)
    from_journal = {
        i
        for i in range(n)  # by an earlier run
        if is_row_of(read_json(work / "points" / f"{i:05d}.json"), i, s["points"][i], executed)
    }
    reused = len(from_journal)
    guess = _base_guess(s) if reused < n else None
    t0 = time.perf_counter()
    # the figures' process imports matplotlib while the points solve
    # (not beside a Dask client's threads)
    worker = PlotWorker() if plots and dask is None else None
    try:
        results = run_blocks(
            run_block, s, blocks, work, guess, workers, dask, progress, worker_timeout, executor
        )
        rows = [
            StudyRow(r)
            for r in sorted((r for res in results for r in res), key=lambda r: r["index"])
        ]
        for row in rows:
            row.journaled = row["index"] in from_journal
        mark_pareto(rows)
        write_study(
            s, rows, out, work, time.perf_counter() - t0, worker=worker, plots=plots, reused=reused
        )
    finally:
        if worker is not None:
            worker.close()
        _PLANNERS.held = None  # this thread's planner, kept for the blocks only
    shutil.rmtree(work, ignore_errors=True)
    return rows


def mark_pareto(rows: Sequence[dict[str, Any]]) -> None:
    """Set ``pareto`` on every row: True when no other feasible point *of the same machine*
    (same values of every swept key outside ``objective.``, ``epsilon.`` and ``limits.``)
    is at least as good in E, Tt and J and better in one. A heavier payload is another
    machine, not a worse plan.
    """

    def machine(r: dict[str, Any]) -> str:
        return json.dumps(
            {
                k: v
                for k, v in r["point"].items()
                if not k.startswith(("objective.", "epsilon.", "limits."))
            },
            sort_keys=True,
            default=str,
        )

    pts = [(machine(r), (r["E"], r["Tt"], r["J"])) if r.get("ok") else None for r in rows]
    for r, a in zip(rows, pts):
        r["pareto"] = a is not None and not any(
            b is not None
            and b[0] == a[0]
            and all(x <= y for x, y in zip(b[1], a[1]))
            and any(x < y for x, y in zip(b[1], a[1]))
            for b in pts
        )
