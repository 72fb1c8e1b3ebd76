"""Result files of a solve, written atomically into their own folder.

``solution.json`` (contract keys: problem, model, status, solver, control_points_rad,
knots, degree, travel_time, initial, optimal, verification, active_constraints),
``trajectory.csv`` (1 kHz, units in the header), ``summary.md`` and the figures.
Everything is first written into a hidden sibling folder, which then replaces the
target in one rename (:func:`~.output.atomic_dir`), so a rerun never leaves a mix of
old and new files.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model.sampling import RATE, uniform_grid
from ..problem import Problem
from ..records import GAInfo, IpoptInfo, LPInfo, Metrics, Solution
from ..units import QUANTITY_UNITS
from .digest import with_digest
from .motor_files import energy_split_lines, motor_check_rows, motor_columns
from .output import atomic_dir, dump_json
from .scenario_files import scenario_lines
from .task_files import segments_dict, task_lines

if TYPE_CHECKING:
    from .plot_worker import PlotWorker


def _metrics_dict(m: Metrics) -> dict[str, float]:
    return {k: float(v) for k, v in asdict(m).items()}


def plain(record: Any) -> dict[str, Any]:
    """A record as plain data, leaving out fields that do not apply (None)."""
    return {k: v for k, v in asdict(record).items() if v is not None}


def solver_dict(sol: Solution) -> dict[str, Any]:
    """``solution.json``'s ``solver``: the solver record, without the GA's unset notes."""
    d = asdict(sol.solver)
    for k in ("picked_rank", "note"):
        if k in d and d[k] is None:
            del d[k]
    return d


def solution_dict(sol: Solution) -> dict[str, Any]:
    """Plain-data view of a solution (the ``solution.json`` content), ending in the
    ``digest`` of the rest (:mod:`.digest`).
    """
    extra: dict[str, Any] = {}
    if sol.ga is not None:
        extra["ga"] = asdict(sol.ga)
    if sol.kept is not None:
        extra["kept"] = sol.kept
    if sol.multistart is not None:
        extra["multistart"] = [asdict(r) for r in sol.multistart]
    task = sol.segment_times is not None
    top = {} if task else {"control_points_rad": np.asarray(sol.control_points).tolist()}
    return with_digest(
        {
            "problem": sol.problem.to_dict(),
            "model": sol.model,
            "status": sol.status.value,
            "ok": sol.ok,
            "solver": solver_dict(sol),
            **top,
            "knots": np.asarray(sol.knots).tolist(),
            "degree": sol.degree,
            "travel_time": sol.travel_time,
            "segments": segments_dict(sol),
            "waypoint_times": sol.waypoint_times,
            "cycle": sol.problem.trajectory.cycle,
            "initial": _metrics_dict(sol.initial),
            "optimal": _metrics_dict(sol.optimal),
            "performance_index_pct": performance_index(sol),
            "verification": sol.verification.to_dict(),
            "active_constraints": [asdict(c) for c in sol.active_constraints],
            "stages": [plain(st) for st in sol.stages],
            **extra,
            "units": {
                "E": "J",
                "Tt": "s",
                "J": "rad/s^3",
                "f": "1",
                "control_points_rad": "rad",
                "df_dlimit": "change of f* per unit of the limit, SI",
            },
        }
    )


def performance_index(sol: Solution) -> dict[str, float]:
    """(initial - optimal) / initial in %, as the paper's tables (time: increase is negative)."""
    a, b = sol.initial, sol.optimal
    return {
        k: 100.0 * (getattr(a, k) - getattr(b, k)) / getattr(a, k) for k in ("f", "E", "Tt", "J")
    }


def final_label(sol: Solution) -> str:
    """Row label of the final plan: "Optimal value" only for a verified optimum."""
    if sol.ok:
        return "Optimal value" if sol.solver.name in ("ipopt", "lp") else "GA best (feasible)"
    return f"Final value, {sol.status.upper()}"


def summary_table(sol: Solution) -> str:
    """Markdown table in the layout of the paper's Tables 2, 3, 5 and 6."""
    a, b, pi = sol.initial, sol.optimal, performance_index(sol)
    rows = [
        "|  | Multi-objective function f | Energy E [J] | Total traveling time Tt [s] | "
        "Jerk J [rad/s^3] |",
        "| :-- | --: | --: | --: | --: |",
        f"| Initial value | {a.f:#.4g} | {a.E:#.4g} | {a.Tt:#.4g} | {a.J:#.4g} |",
        f"| {final_label(sol)} | {b.f:#.4g} | {b.E:#.4g} | {b.Tt:#.4g} | {b.J:#.4g} |",
        f"| Performance index | {pi['f']:.1f} % | {pi['E']:.1f} % | {pi['Tt']:.1f} % | "
        f"{pi['J']:.1f} % |",
    ]
    return "\n".join(rows)


def stage_table(sol: Solution) -> str:
    """Markdown table of the stages (e.g. GA alone, then GA + IPOPT), side by side."""
    rows = [
        "| stage | status | f | E [J] | Tt [s] | J [rad/s^3] | time [s] |",
        "| :-- | :-- | --: | --: | --: | --: | --: |",
    ]
    names = {
        "ga": "GA alone",
        "ipopt": "GA + IPOPT" if sol.stages and sol.stages[0].stage == "ga" else "IPOPT",
        "lp": "linear programs",
    }
    rows += [
        f"| {names.get(st.stage, st.stage)} | {st.status} | {st.f:#.4g} | {st.E:#.4g} | "
        f"{st.Tt:#.4g} | {st.J:#.4g} | {st.time_s:#.4g} |"
        for st in sol.stages
    ]
    return "\n".join(rows)


def summary_markdown(sol: Solution) -> str:
    """``summary.md``: status, the paper-style table, stages, verification, active limits."""
    s, v = sol.solver, sol.verification
    lines = [
        f"# {sol.problem.name}, {sol.model} model",
        "",
        f"Status: **{sol.status}** ({solver_line(sol)}, build {s.build_time_s:.3f} s, "
        f"solve {s.solve_time_s:.3f} s)",
        "",
        summary_table(sol),
        "",
        f"Energy: {energy_words(sol)}; weights K = "
        f"{list(sol.problem.objective.weights)}; {time_reference_words(sol.problem)}.",
        "",
    ]
    if sol.stages:
        lines += ["## Stages", "", stage_table(sol), ""]
        if sol.kept == "ga":
            lines += [
                "IPOPT did not improve on the GA's plan from its start; the GA's plan is kept.",
                "",
            ]
    if sol.multistart is not None:
        lines += [
            "## Multistart",
            "",
            "| start | GA f | status | f | iterations | time [s] |",
            "| --: | --: | :-- | --: | --: | --: |",
        ]
        lines += [
            f"| {r.start} | {r.ga_f:.4f} | {r.status} | {r.f:.4f} | {r.iterations} | "
            f"{r.time_s:.3f} |"
            for r in sol.multistart
        ]
        lines.append("")
    lines += [
        "## Verification on a 1 kHz grid",
        "",
        "| check | max violation |",
        "| :-- | --: |",
        f"| crank angles [rad] | {v.alpha_rad:.3g} |",
        f"| slider strokes [m] | {v.stroke_m:.3g} |",
        f"| torques [N m] | {v.torque_Nm:.3g} |",
        f"| travel time [s] | {v.time_s:.3g} |",
        f"| start / end pose [rad] | {max(v.start_rad, v.end_rad):.3g} |",
        rest_row(sol),
        "| E: fine grid vs quadrature (rel. to the integral of abs power) | "
        f"{v.energy_rel_diff:.3g} |",
        "| max abs jerk on the grid / J [rad/s^3] | "
        f"{v.jerk_fine_grid_rad_s3:.4g} / {v.jerk_reported_rad_s3:.4g} |",
        "| velocity / acceleration / jerk limits [rad/s, rad/s^2, rad/s^3] | "
        f"{v.velocity_rad_s:.3g} / {v.acceleration_rad_s2:.3g} / {v.jerk_limit_rad_s3:.3g} |",
        *motor_check_rows(v),
        "",
        "Violated: " + (", ".join(v.violated) if v.violated else "none"),
        "",
        *energy_split_lines(sol),
        ends_line(sol),
        "",
        references_line(sol),
        "",
        *task_lines(sol),
        *scenario_lines(sol),
        "## Active constraints",
        "",
    ]
    if sol.active_constraints:
        lines += ["| limit | where | df*/d(limit) | unit |", "| :-- | :-- | --: | :-- |"]
        lines += [
            f"| {c.name} ({c.side}) | {c.where}"
            f"{f', scenario {c.scenario}' if c.scenario else ''} | {c.df_dlimit:.4g} | {c.unit} |"
            for c in sol.active_constraints
        ]
    else:
        lines.append("none")
    return "\n".join(lines) + "\n"


def energy_words(sol: Solution) -> str:
    """What E is, in words."""
    mode = sol.problem.objective.energy
    if mode == "electrical":
        return "electrical energy from the supply (geared DC motors, actuators section)"
    return f"{mode} actuator work"


def solver_line(sol: Solution) -> str:
    """How the plan was produced, in a few words (IPOPT's status or the GA's run)."""
    s = sol.solver
    if isinstance(s, IpoptInfo):
        return f"IPOPT: {s.return_status}, {s.iterations} iterations"
    if isinstance(s, GAInfo):
        return f"GA alone: {s.generations} generations, {s.evaluations} evaluations"
    if isinstance(s, LPInfo):
        return (
            f"linear programs (HiGHS, {s.backend}): {s.return_status}, {s.lps} LPs; "
            f"no plan of this spline is faster than {s.lower_bound_s:.6g} s"
        )
    if s.name == "precheck":
        return f"proven before any solve: {s.return_status}; the initial trajectory is written"
    return f"{s.name}: {s.return_status}"


def ends_line(sol: Solution) -> str:
    """The plan's ends in one sentence: the steps the jerk score never counts, or, for a
    cycle that flies through its start, the motion it starts and ends with.
    """
    st, v = sol.verification.end_steps, sol.verification
    if not st:
        return "End steps: not measured."
    a, t = st.get("acceleration", [0.0, 0.0]), st.get("torque", [0.0, 0.0])
    b = sol.problem.trajectory.boundary
    if not sol.problem.task_points[0].rest:
        return (
            "Ends: the cycle flies through its start (trajectory.rest_at_start: false), so the "
            "plan is periodic: at t = 0 and Tt the cranks move at up to "
            f"{max(v.rest_start_rad_s, v.rest_end_rad_s):.4g} rad/s and accelerate at up to "
            f"{max(a):.4g} rad/s^2. The first period cannot start from rest: start it from that "
            "moving state, plan a run-in and run-out from rest with the cycle (trajectory.run_in: "
            "true, trajectory.periods: K), or set trajectory.rest_at_start: true."
        )
    if sol.problem.trajectory.run_in:
        K = sol.problem.trajectory.run_in_periods
        return (
            f"Ends: a run-in from rest, {K} period(s) of the cycle flown through its start, a "
            "run-out to rest (trajectory.run_in: true): v = "
            f"{max(v.rest_start_rad_s, v.rest_end_rad_s):.3g} rad/s and a = {max(a):.3g} rad/s^2 "
            "at t = 0 and Tt."
        )
    if max(a + t) <= 1e-9:
        return (
            f"End steps: none (trajectory.boundary: {b}: v = a = 0 at both ends; the torques start "
            "and end at the static holding torques)."
        )
    cure = (
        "'acceleration' makes the ends smooth"
        if b == "velocity"
        else "which holds a = 0 there: this plan breaks it, see Violated"
    )
    return (
        f"End steps: the acceleration jumps by {a[0]:.4g} / {a[1]:.4g} rad/s^2 and the torque by "
        f"{t[0]:.4g} / {t[1]:.4g} N m from the holding torque at start / end (trajectory.boundary: "
        f"{b}; {cure})."
    )


def rest_row(sol: Solution) -> str:
    """The verification table's row of the rests at the ends, over the ends that rest."""
    v, pts = sol.verification, sol.problem.task_points
    values = [
        x
        for x, rests in ((v.rest_start_rad_s, pts[0].rest), (v.rest_end_rad_s, pts[-1].rest))
        if rests
    ]
    if not values:
        return "| rest at start / end [rad/s] | not required: the cycle flies through its start |"
    return f"| rest at start / end [rad/s] | {max(values):.3g} |"


def time_reference_words(problem: Problem) -> str:
    """T0 [s] in words: the initial motion's time, plus the dwells of a task that has them."""
    T0, dwell = problem.trajectory.initial_time, problem.dwell_time
    return (
        f"T0 = {T0:g} s of motion + {dwell:g} s of dwells = {problem.reference_time:g} s"
        if dwell
        else f"T0 = {T0:g} s"
    )


def references_line(sol: Solution) -> str:
    """Which E0, J0, T0 normalise f: the printed numbers reproduce the printed f."""
    ref = sol.problem.objective.reference or {}
    src = "objective.reference" if ref else "the initial trajectory"
    E0 = ref.get("energy", abs(sol.initial.E))  # the magnitude: a signed work may be negative
    return (
        f"References: E0 = {E0:.6g} J, J0 = {ref.get('jerk', sol.initial.J):.6g} "
        f"rad/s^3 ({src}), {time_reference_words(sol.problem)}; f = K1 E/E0 + K2 Tt/T0 + K3 J/J0."
    )


def trajectory_csv(
    sol: Solution,
    path: Path,
    rate: float = RATE,
    status_line: bool = False,
    times: np.ndarray | None = None,
) -> float:
    """Samples of the plan on a uniform grid ending exactly at Tt (``rate`` [Hz] rounded so
    that Tt is a whole number of steps), or at ``times`` [s] when given, units in the
    header; returns the rate used (``rate`` itself with ``times``). With ``status_line`` (a
    file that travels alone, an export) a first ``#`` line names the problem, the model and
    the plan's status.
    """
    t, used = (times, rate) if times is not None else uniform_grid(sol.travel_time, rate)
    S = sol.sample(t)
    cols, names = [S.t], [f"t [{QUANTITY_UNITS['t']}]"]
    for key in ("alpha", "dalpha", "ddalpha", "jerk", "tau", "power"):
        for i in range(3):
            cols.append(getattr(S, key)[i])
            names.append(f"{key}_{i + 1} [{QUANTITY_UNITS[key]}]")
    for i, c in enumerate("xyz"):
        cols.append(S.P[i])
        names.append(f"{c}_P [{QUANTITY_UNITS['P']}]")
    for i in range(3):
        cols.append(S.s[i])
        names.append(f"s_{i + 1} [{QUANTITY_UNITS['s']}]")
    motor_cols, motor_names = motor_columns(S)
    cols += motor_cols
    names += motor_names
    first = (
        f"# {sol.problem.name}, {sol.model} model, status: {sol.status.value}\n"
        if status_line
        else ""
    )
    np.savetxt(
        path,
        np.column_stack(cols),
        delimiter=",",
        header=first + ",".join(names),
        comments="",
        fmt="%.17g",
    )  # round-trips every double: the last row is Tt exactly
    return used


def save_solution(
    sol: Solution,
    directory: str | Path,
    plots: bool = True,
    worker: PlotWorker | None = None,
    rate: float = RATE,
    animate: bool = False,
) -> Path:
    """Write solution.json, trajectory.csv, summary.md and (optionally) the figures,
    rendered by ``worker`` (a :class:`~.plot_worker.PlotWorker`) when given, while the other
    files are written.
    """
    from .plot_worker import (
        figures_drawn,
    )  # imports no matplotlib: the figures' process or renderer does

    with atomic_dir(directory) as tmp, figures_drawn(sol, tmp, worker) if plots else nullcontext():
        (tmp / "solution.json").write_text(dump_json(solution_dict(sol)))
        used = trajectory_csv(sol, tmp / "trajectory.csv", rate)
        (tmp / "summary.md").write_text(
            summary_markdown(sol) + f"\ntrajectory.csv: {used:.6g} Hz "
            f"({round(sol.travel_time * used)} equal steps of "
            f"{1e3 / used:.6g} ms, the last row at Tt = {sol.travel_time:.6g} s).\n"
        )
        if animate:
            from .animation import animate as write_gif

            write_gif(sol, tmp / "motion.gif")
    return Path(directory)
