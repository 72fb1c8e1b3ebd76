"""Figures of a solution (matplotlib, Agg): the paper's Figs 3-6 and two more.

torques.png (Figs 3/5: tau_i(t), initial vs optimal), path.png (Figs 4/6: 3-D path of P),
angles.png (alpha_i(t) with the limits), jerk.png (alpha_i'''(t) with +-J).
Every axis carries its unit.

Rendering works from plain arrays (:func:`figure_data`), so it can run in a helper
process: :class:`PlotWorker` forks one at the start of a CLI run, where importing
matplotlib (about 0.4 s here) overlaps the solve on the second core.
"""
from __future__ import annotations

import multiprocessing as mp
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..model.kinematics import platform_pose
from ..model.sampling import fine_grid, sample_path
from ..records import Solution
from ..units import quantity_label
from .style import DPI, LEG_COLORS, LEG_MARKERS, LEG_STYLES, use_style


def plan_label(sol: Solution) -> str:
    """What the plan is, for titles and legends: optimal, GA-only, or its failure status."""
    if not sol.ok:
        return f"{sol.status.value.upper().replace('_', ' ')} plan"
    return "optimal plan" if sol.solver.name == "ipopt" else "GA-only plan (feasible)"


def figure_data(sol: Solution) -> dict[str, Any]:
    """Everything the figures show, as numpy arrays and plain values (picklable)."""
    pr, model = sol.problem, sol.model
    keys = ("t", "tau", "P", "alpha", "jerk")
    path0 = pr.initial_path
    ini = sample_path(pr, model, path0, fine_grid(path0.total))
    opt = sol.sample()
    return {"title": f"{pr.name}, {model} model", "label": plan_label(sol),
            "initial": {k: getattr(ini, k) for k in keys},
            "optimal": {k: getattr(opt, k) for k in keys}, "torque_limits": pr.torque_limits,
            "alpha_limits_deg": np.array(pr.limits.alpha_deg, dtype=float), "J": sol.optimal.J,
            "jerk_limits": pr.kinematic_limits("jerk"),
            "marks": sol.waypoint_times[1:-1] if pr.is_task else [],
            "points_P": np.array([platform_pose(pr, pt.alpha)[0] for pt in pr.task_points[1:-1]]).reshape(-1, 3),
            "motor": opt.motor, "motor_limits": {k: pr.motor_limits(k) for k in ("current", "voltage")},
            "ga_history": sol.ga.history if sol.ga is not None else None}


def _jobs(data: dict[str, Any]) -> list[tuple[Any, str]]:
    """(renderer, file name) of every figure ``data`` has."""
    jobs: list[tuple[Any, str]] = [(_torques, "torques.png"), (_path, "path.png"), (_angles, "angles.png"),
                                   (_jerk, "jerk.png")]
    if data.get("ga_history"):
        jobs.append((_ga_history, "ga_history.png"))
    if data.get("motor") is not None:
        from .motor_files import motor_figure
        jobs.append((motor_figure, "motors.png"))
    return jobs


def render(data: dict[str, Any], directory: Path, processes: int = 1) -> list[Path]:
    """Write the figures of ``data`` (see :func:`figure_data`) into ``directory``; with
    ``processes`` = 2 (and ``fork``), a forked copy of this process draws every other one.
    """
    return draw(_jobs(data), data, directory, processes)


def draw(jobs: list[tuple[Any, str]], data: Any, directory: Path, processes: int = 1) -> list[Path]:
    """Call ``fn(data, directory / name)`` for every (fn, name) of ``jobs``; with
    ``processes`` = 2 (and ``fork``), a forked copy of this process draws every other one.
    """
    use_style()
    directory = Path(directory)
    child = 0
    if processes > 1 and len(jobs) > 1 and hasattr(os, "fork"):
        child = os.fork()
        if child == 0:                      # the copy: the odd figures, then leave at once
            code = 0
            try:
                for fn, name in jobs[1::2]:
                    fn(data, directory / name)
            except BaseException:
                code = 1
            os._exit(code)
        mine = jobs[0::2]
    else:
        mine = jobs
    for fn, name in mine:
        fn(data, directory / name)
    if child and os.waitpid(child, 0)[1] != 0:
        raise RuntimeError("a figure failed to render in the forked copy")
    return [directory / name for _, name in jobs]


def _torques(data: dict[str, Any], path: Path) -> Path:
    from matplotlib.figure import Figure
    ini, opt, title, label = data["initial"], data["optimal"], data["title"], data["label"]
    fig = Figure(figsize=(6.4, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    peak = max(np.abs(ini["tau"]).max(), np.abs(opt["tau"]).max())
    for i, ax in enumerate(axes):
        ax.plot(ini["t"], ini["tau"][i], LEG_STYLES[1], color="0.45", lw=1.2, label="initial")
        ax.plot(opt["t"], opt["tau"][i], color=LEG_COLORS[i], lw=1.8, label=label)
        shown = False
        for v in data["torque_limits"][i]:
            if np.isfinite(v) and abs(v) < 3 * peak:     # show a limit only when it is near
                ax.axhline(v, color="r", lw=1.0, ls=":", label=None if shown else "torque limit")
                shown = True
        ax.set_ylabel(f"{quantity_label('tau', f'tau_{i + 1}')}")
        _marks(ax, data)
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    axes[0].set_title(f"Actuator torques, {label}, {title}")
    axes[-1].set_xlabel(quantity_label("t"))
    fig.subplots_adjust(left=0.14, right=0.97, top=0.95, bottom=0.07, hspace=0.15)
    return _save(fig, path)


def _path(data: dict[str, Any], path: Path) -> Path:
    from matplotlib.figure import Figure
    ini, opt, title, label = data["initial"], data["optimal"], data["title"], data["label"]
    fig = Figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot(projection="3d")
    P0, P1 = 1e3 * ini["P"], 1e3 * opt["P"]
    ax.plot(*P0, "--", color="0.45", lw=1.2, label="initial")
    ax.plot(*P1, color="tab:blue", lw=2.0, label=label)
    ax.scatter(*P1[:, 0], color="tab:green", s=30, marker="o", label="start")
    ax.scatter(*P1[:, -1], color="tab:red", s=40, marker="s", label="end")
    if len(data.get("points_P", [])):
        ax.scatter(*(1e3 * data["points_P"].T), color="k", s=45, marker="^", label="waypoints")
    both = np.concatenate([P0, P1], axis=1)
    lo, hi = both.min(axis=1), both.max(axis=1)
    pad = 0.08 * max(float((hi - lo).max()), 1e-3)
    for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):   # fitted to the data
        setter(lo[k] - pad, hi[k] + pad)
    ax.set_box_aspect(tuple(np.maximum(hi - lo + 2 * pad, 1e-9)))
    ax.set_xlabel("x_P [mm]")
    ax.set_ylabel("y_P [mm]")
    ax.set_zlabel("z_P [mm]")
    ax.set_title(f"Path of the platform centre P, {label}, {title}")
    ax.legend(loc="upper left")
    fig.subplots_adjust(left=0.0, right=0.95, top=0.93, bottom=0.03)
    return _save(fig, path)


def _angles(data: dict[str, Any], path: Path) -> Path:
    from matplotlib.figure import Figure
    ini, opt, title, label = data["initial"], data["optimal"], data["title"], data["label"]
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    for i in range(3):
        ax.plot(ini["t"], np.degrees(ini["alpha"][i]), LEG_STYLES[1], color=LEG_COLORS[i], lw=1.0, alpha=0.6,
                label=f"alpha_{i + 1}, initial")
        ax.plot(opt["t"], np.degrees(opt["alpha"][i]), color=LEG_COLORS[i], lw=1.8, marker=LEG_MARKERS[i],
                markevery=0.1, label=f"alpha_{i + 1}, {label}")
        for v in data["alpha_limits_deg"][i]:
            ax.axhline(v, color=LEG_COLORS[i], lw=0.8, ls=":")
    _marks(ax, data)
    _finish(ax, "crank angle [deg]", f"Crank angles (dotted: limits), {title}")
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.12)
    return _save(fig, path)


def _jerk(data: dict[str, Any], path: Path) -> Path:
    from matplotlib.figure import Figure
    ini, opt, title, label = data["initial"], data["optimal"], data["title"], data["label"]
    fig = Figure(figsize=(6.4, 6.4))
    axes = fig.subplots(3, 1, sharex=True)           # one panel per leg: no leg hides another
    for i, ax in enumerate(axes):
        ax.step(ini["t"], ini["jerk"][i], LEG_STYLES[1], where="post", color="0.45", lw=1.0, label="initial")
        ax.step(opt["t"], opt["jerk"][i], where="post", color=LEG_COLORS[i], lw=1.8, label=label)
        ax.axhline(data["J"], color="k", lw=0.8, ls=":", label="+-J of the plan")
        ax.axhline(-data["J"], color="k", lw=0.8, ls=":")
        lim = data["jerk_limits"][i]
        if np.isfinite(lim):
            ax.axhline(lim, color="r", lw=1.0, ls="-.", label="jerk limit")
            ax.axhline(-lim, color="r", lw=1.0, ls="-.")
        ax.set_ylabel(quantity_label("jerk", f"jerk_{i + 1}"))
        ax.grid(alpha=0.3)
        ax.legend(loc="best", ncol=2)
    axes[0].set_title(f"Crank jerks, {label}, {title}")
    axes[-1].set_xlabel(quantity_label("t"))
    fig.subplots_adjust(left=0.15, right=0.97, top=0.94, bottom=0.08, hspace=0.15)
    return _save(fig, path)


def _ga_history(data: dict[str, Any], path: Path) -> Path:
    from matplotlib.figure import Figure
    hist, title = data["ga_history"], data["title"]
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    gens = np.arange(1, len(hist["best_f"]) + 1)
    ax.plot(gens, hist["best_f"], lw=1.8, label="best f")
    ax.plot(gens, hist["mean_f"], "--", label="mean f of the feasible individuals")
    ax.set_xlabel("generation [-]")
    ax.set_ylabel("f [-]")
    ax.set_title(f"GA convergence, {title}")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.12)
    return _save(fig, path)


def _marks(ax: Any, data: dict[str, Any]) -> None:
    """Vertical lines at the times the plan reaches its waypoints."""
    for k, t in enumerate(data.get("marks", [])):
        ax.axvline(t, color="0.3", lw=0.8, ls="--", label="waypoint" if k == 0 else None)


def _finish(ax: Any, ylabel: str, title: str) -> None:
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(ncol=2)
    ax.grid(alpha=0.3)


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def solution_figures(sol: Solution, directory: Path, worker: PlotWorker | None = None) -> None:
    """Write the figures of ``sol``, in ``worker`` when one is given."""
    data = figure_data(sol)
    if worker is None:
        render(data, directory)
    else:
        worker.render(data, directory)


def _serve(conn: Any, parent_end: Any) -> None:
    import io
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the parent's to handle
    parent_end.close()        # our copy of it: the parent's death must reach recv() as EOF

    use_style()                # the point of the worker: pay for the matplotlib import early
    from matplotlib.figure import Figure
    # warm up fonts, text layout and the 3-D axes while the parent is still solving
    fig = Figure(figsize=(2, 2))
    ax = fig.add_subplot(projection="3d")
    ax.plot([0, 1], [0, 1], [0, 1], label="x")
    ax.set_xlabel("x [mm]")
    ax.legend()
    fig.savefig(io.BytesIO(), format="png", dpi=DPI)
    try:
        job = conn.recv()
    except EOFError:          # the parent died (or was killed) before it sent a job
        return
    if job is None:
        return
    try:
        job[0](job[1], job[2], processes=2)   # two cores: the solve is over by now
        conn.send(None)
    except BaseException as exc:            # reported to the parent, which re-raises
        conn.send(repr(exc))


class PlotWorker:
    """A forked helper process that imports matplotlib at once and renders one job: a
    solution's figures (:func:`render`) or any ``renderer(data, directory, processes)``
    of the same form, such as a study's.

    Falls back to rendering in-process where ``fork`` is unavailable.
    """

    def __init__(self) -> None:
        self._proc: Any = None
        if "fork" in mp.get_all_start_methods():
            ctx = mp.get_context("fork")
            self._conn, child = ctx.Pipe()
            self._proc = ctx.Process(target=_serve, args=(child, self._conn), daemon=True)
            self._proc.start()
            child.close()

    def render(self, data: Any, directory: Path, renderer: Any = render) -> None:
        """``renderer(data, directory)`` in the worker (or here); raise its error.
        ``renderer`` is a module-level function (it is sent by name).
        """
        if self._proc is None:
            renderer(data, directory)
            return
        try:
            self._conn.send((renderer, data, Path(directory)))
            err = self._conn.recv()
        except (OSError, EOFError) as exc:      # it died (killed, out of memory) before replying
            self._proc.join(timeout=5)
            code, self._proc = self._proc.exitcode, None
            raise RuntimeError(f"plot worker died before drawing the figures (exit code {code})") from exc
        self._proc.join()
        self._proc = None
        if err is not None:
            raise RuntimeError(f"plot worker failed: {err}")

    def close(self) -> None:
        """Stop the worker if it was never given a job."""
        if self._proc is not None:
            try:
                self._conn.send(None)
            except OSError:                     # it is gone already
                pass
            self._proc.join(timeout=5)
            self._proc = None
