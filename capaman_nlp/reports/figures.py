"""Figures of a solution (matplotlib, Agg): the paper's Figs 3-6 and two more.

torques.png (Figs 3/5: tau_i(t), initial vs optimal), path.png (Figs 4/6: 3-D path of P),
angles.png (alpha_i(t) with the limits), jerk.png (alpha_i'''(t) with +-J), motion.png
(alpha_i' and alpha_i'' with the velocity and acceleration limits), ga_history.png and,
with motors, motors.png. 150 dpi, one style (:mod:`.style`: the initial trajectory dashed
grey, limits dotted red, waypoints thin purple lines, dwells purple bands), every axis
with its unit, every legend below the axes.

Each ``*_figure(data)`` builds a matplotlib Figure (tests read its axes, lines and
legends); :func:`figures` builds every one of ``data`` unsaved, :func:`_save` writes one.
They work from plain arrays (:func:`figure_data`, picklable), so another process can draw
them, and take their axes from :func:`new_axes`: an empty figure of that layout made ahead
(by :func:`.plot_worker.prepare`) when there is one, the same figure made earlier. Which
process draws and saves them, and when, is :mod:`.plot_worker`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..model.kinematics import platform_pose
from ..model.sampling import fine_grid, sample_path
from ..records import Solution
from ..units import QUANTITY_UNITS, quantity_label
from .style import (
    BOUND,
    DPI,
    DWELL,
    INITIAL,
    LEG_COLORS,
    LEG_MARKERS,
    LIMIT,
    MARK,
    legend_room,
    use_style,
)


def plan_label(sol: Solution) -> str:
    """What the plan is, for titles and legends: optimal, GA-only, or its failure status."""
    if not sol.ok:
        return f"{sol.status.value.upper().replace('_', ' ')} plan"
    return "optimal plan" if sol.solver.name in ("ipopt", "lp") else "GA-only plan (feasible)"


def figure_data(sol: Solution) -> dict[str, Any]:
    """Everything the figures show, as numpy arrays and plain values (picklable)."""
    pr, model = sol.problem, sol.model
    keys = ("t", "tau", "P", "alpha", "dalpha", "ddalpha", "jerk")
    path0 = pr.initial_path
    ini = sample_path(pr, model, path0, fine_grid(path0.total))
    opt = sol.sample()
    plan = sol.path
    dwells = [(float(a), float(a + w)) for a, w in zip(plan.arrivals, plan.dwells) if w > 0]
    return {
        "title": f"{pr.name}, {model} model",
        "label": plan_label(sol),
        "initial": {k: getattr(ini, k) for k in keys},
        "optimal": {k: getattr(opt, k) for k in keys},
        "torque_limits": pr.torque_limits,
        "alpha_limits_deg": np.array(pr.limits.alpha_deg, dtype=float),
        "J": sol.optimal.J,
        "jerk_limits": pr.kinematic_limits("jerk"),
        "velocity_limits": pr.kinematic_limits("velocity"),
        "acceleration_limits": pr.kinematic_limits("acceleration"),
        "marks": sol.waypoint_times[1:-1] if pr.is_task else [],
        "dwells": dwells if pr.is_task else [],
        "points_P": np.array(
            [platform_pose(pr, pt.alpha)[0] for pt in pr.task_points[1:-1]]
        ).reshape(-1, 3),
        "motor": opt.motor,
        "motor_initial": ini.motor,
        "motor_limits": {k: pr.motor_limits(k) for k in ("current", "voltage")},
        "ga_history": sol.ga.history if sol.ga is not None else None,
        "scenario_tau": _scenario_torques(sol),
    }


def _scenario_torques(sol: Solution) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, t [s], tau (3, N) [N m]) of the plan on each scenario's machine (the nominal's
    is the plan's own curve); empty without scenarios.
    """
    if not sol.problem.is_robust:
        return []
    t = fine_grid(sol.path.total)
    return [
        (name, t, sample_path(m, sol.model, sol.path, t).tau)
        for name, m in sol.problem.machines[1:]
    ]


def _jobs(data: dict[str, Any]) -> list[tuple[Any, str]]:
    """(figure builder, file name) of every figure ``data`` has."""
    jobs: list[tuple[Any, str]] = [
        (torques_figure, "torques.png"),
        (path_figure, "path.png"),
        (angles_figure, "angles.png"),
        (jerk_figure, "jerk.png"),
        (motion_figure, "motion.png"),
    ]
    if data.get("ga_history"):
        jobs.append((ga_history_figure, "ga_history.png"))
    if data.get("motor") is not None:
        jobs.append((motor_figure, "motors.png"))
    return jobs


def figures(data: dict[str, Any]) -> dict[str, Any]:
    """Name -> matplotlib Figure of every figure of ``data``, unsaved (for tests and notebooks)."""
    use_style()
    return {name: fn(data) for fn, name in _jobs(data)}


def new_figure(width: float, height: float) -> Any:
    """An unattached matplotlib Figure (no pyplot state) of ``width`` x ``height`` [in]."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height))


#: A figure's layout: width, height [in], rows, columns (sharing x), projection (None: 2-D).
Layout = tuple[float, float, int, int, "str | None"]
#: The empty figures made ahead, by layout: :func:`.plot_worker.prepare` adds them,
#: :func:`new_axes` takes them.
_prepared: dict[Layout, list[tuple[Any, Any]]] = {}


def new_axes(
    width: float, height: float, rows: int = 1, cols: int = 1, projection: str | None = None
) -> Any:
    """(Figure, axes) of a new figure: one Axes, or the rows x cols array of them sharing
    x; one that :func:`.plot_worker.prepare` made ahead when it has this layout (the same
    figure, made earlier).
    """
    ready = _prepared.get((width, height, rows, cols, projection))
    return ready.pop() if ready else _blank((width, height, rows, cols, projection))


def _blank(layout: Layout) -> tuple[Any, Any]:
    width, height, rows, cols, projection = layout
    fig = new_figure(width, height)
    if projection is not None:
        return fig, fig.add_subplot(projection=projection)
    return fig, fig.subplots(rows, cols, sharex=True) if rows * cols > 1 else fig.subplots()


def limit_lines(ax: Any, values: Any, peak: float, what: str, unit: str) -> None:
    """Horizontal lines at the finite ``values`` (a limit's sides), labelled with their
    values; one more than 3x the data's ``peak`` away is drawn but does not stretch the
    axis (its label says "off scale").
    """
    finite = [float(v) for v in np.atleast_1d(values) if np.isfinite(v)]
    if not finite:
        return
    lo, hi = ax.get_ylim()
    far = [v for v in finite if abs(v) > 3 * max(peak, 1e-12)]
    text = ", ".join(f"{v:+.3g}" for v in sorted(set(finite)))
    label = f"{what} limit ({text} {unit}" + (", off scale)" if far else ")")
    for k, v in enumerate(finite):
        ax.axhline(v, **LIMIT, label=label if k == 0 else None)
    near = [v for v in finite if v not in far]
    span = hi - lo
    ax.set_ylim(min([lo, *near]) - 0.04 * span, max([hi, *near]) + 0.04 * span)


def marks(ax: Any, data: dict[str, Any]) -> None:
    """Waypoints and segment boundaries (vertical lines) and dwells (bands),
    one style everywhere.
    """
    for k, t in enumerate(data.get("marks", [])):
        ax.axvline(t, **MARK, label="waypoint / segment boundary" if k == 0 else None)
    for k, (a, b) in enumerate(data.get("dwells", [])):
        ax.axvspan(a, b, **DWELL, label="dwell" if k == 0 else None)


def _per_leg(
    data: dict[str, Any],
    key: str,
    name: str,
    symbol: str,
    limits: Any,
    what: str,
    title: str,
    step: bool = False,
) -> Any:
    """Three panels, one per leg: ``key`` of the initial trajectory and of the plan, the
    limits (``limits[i]``: the sides of leg i), the marks.
    """
    ini, opt, label = data["initial"], data["optimal"], data["label"]
    fig, axes = new_axes(6.4, 6.8, 3, 1)
    for i, ax in enumerate(axes):
        if step:
            ax.step(ini["t"], ini[key][i], where="post", **INITIAL, label="initial")
            ax.step(opt["t"], opt[key][i], where="post", color=LEG_COLORS[i], lw=1.6, label=label)
        else:
            ax.plot(ini["t"], ini[key][i], **INITIAL, label="initial")
            ax.plot(opt["t"], opt[key][i], color=LEG_COLORS[i], lw=1.6, label=label)
        peak = float(max(np.abs(ini[key][i]).max(), np.abs(opt[key][i]).max()))
        limit_lines(ax, limits[i], peak, what, QUANTITY_UNITS[name])
        marks(ax, data)
        ax.set_ylabel(quantity_label(name, f"{symbol}_{i + 1}"))
    axes[0].set_title(f"{title}, {label}, {data['title']}")
    axes[-1].set_xlabel(quantity_label("t"))
    return fig, axes


#: Line styles of the scenarios' torques (a robust plan);
#: more scenarios than styles share one label.
SCENARIO_STYLES = ("--", ":", "-.", (0, (5, 1, 1, 1)))


def torques_figure(data: dict[str, Any]) -> Any:
    """Figs 3/5: tau_i(t), initial and plan, with the torque limits of each leg and side;
    for a robust plan, the same plan's torques on every scenario's machine too.
    """
    fig, axes = _per_leg(
        data, "tau", "tau", "tau", data["torque_limits"], "torque", "Actuator torques"
    )
    scen = data.get("scenario_tau") or []
    for k, (name, t, tau) in enumerate(scen):
        many = len(scen) > len(SCENARIO_STYLES)
        label = (
            (f"plan on the {len(scen)} scenarios" if k == 0 else None)
            if many
            else f"plan, scenario {name}"
        )
        for i, ax in enumerate(axes):
            ax.plot(
                t,
                tau[i],
                color=LEG_COLORS[i],
                lw=0.9,
                alpha=0.8,
                label=label,
                ls=SCENARIO_STYLES[0 if many else k],
            )
    return legend_room(fig, axes, 2 if scen else 3, left=0.14, right=0.97, top=0.95, hspace=0.12)


def jerk_figure(data: dict[str, Any]) -> Any:
    """alpha_i'''(t) with the plan's +-J and the jerk limits."""
    lim = np.asarray(data["jerk_limits"], dtype=float)
    fig, axes = _per_leg(
        data,
        "jerk",
        "jerk",
        "jerk",
        np.stack([-lim, lim], axis=1),
        "jerk",
        "Crank jerks",
        step=True,
    )
    for ax in axes:
        ax.axhline(data["J"], **BOUND, label="+-J of the plan")
        ax.axhline(-data["J"], **BOUND)
    return legend_room(fig, axes, 3, left=0.15, right=0.97, top=0.95, hspace=0.12)


def motion_figure(data: dict[str, Any]) -> Any:
    """Crank rates and accelerations per leg, with the velocity and acceleration limits."""
    ini, opt, label = data["initial"], data["optimal"], data["label"]
    fig, axes = new_axes(8.0, 6.8, 3, 2)
    for j, (key, symbol, what) in enumerate(
        (("dalpha", "alpha'", "velocity"), ("ddalpha", "alpha''", "acceleration"))
    ):
        lim = np.asarray(data[f"{what}_limits"], dtype=float)
        for i in range(3):
            ax = axes[i, j]
            ax.plot(ini["t"], ini[key][i], **INITIAL, label="initial")
            ax.plot(opt["t"], opt[key][i], color=LEG_COLORS[i], lw=1.6, label=label)
            peak = float(max(np.abs(ini[key][i]).max(), np.abs(opt[key][i]).max()))
            limit_lines(ax, [-lim[i], lim[i]], peak, what, QUANTITY_UNITS[key])
            marks(ax, data)
            ax.set_ylabel(quantity_label(key, f"{symbol}_{i + 1}"))
        axes[-1, j].set_xlabel(quantity_label("t"))
    axes[0, 0].set_title("Crank rates")
    axes[0, 1].set_title("Crank accelerations")
    fig.suptitle(f"Crank rates and accelerations, {label}, {data['title']}", fontsize=10)
    return legend_room(
        fig, axes.ravel(), 3, left=0.1, right=0.98, top=0.91, hspace=0.12, wspace=0.32
    )


def angles_figure(data: dict[str, Any]) -> Any:
    """alpha_i(t) of the initial trajectory and the plan, with each leg's limits."""
    ini, opt, title, label = data["initial"], data["optimal"], data["title"], data["label"]
    fig, ax = new_axes(6.4, 5.2)
    for i in range(3):
        ax.plot(
            ini["t"],
            np.degrees(ini["alpha"][i]),
            **{**INITIAL, "color": LEG_COLORS[i]},
            alpha=0.7,
            label=f"alpha_{i + 1}, initial",
        )
        ax.plot(
            opt["t"],
            np.degrees(opt["alpha"][i]),
            color=LEG_COLORS[i],
            lw=1.6,
            marker=LEG_MARKERS[i],
            markevery=0.1,
            ms=4,
            label=f"alpha_{i + 1}, {label}",
        )
        for k, v in enumerate(data["alpha_limits_deg"][i]):
            ax.axhline(
                v,
                **{**LIMIT, "color": LEG_COLORS[i]},
                label=f"alpha_{i + 1} limits" if k == 0 else None,
            )
    marks(ax, data)
    ax.set_xlabel(quantity_label("t"))
    ax.set_ylabel("crank angle alpha_i [deg]")
    ax.set_title(f"Crank angles, {title}")
    return legend_room(fig, [ax], 3, left=0.12, right=0.97, top=0.94)


def path_figure(data: dict[str, Any]) -> Any:
    """Figs 4/6: the 3-D path of the platform centre P; start and end both visible when
    they coincide (a cycle): a large open circle and a small filled square.
    """
    ini, opt, title, label = data["initial"], data["optimal"], data["title"], data["label"]
    fig, ax = new_axes(6.4, 6.0, projection="3d")
    P0, P1 = 1e3 * ini["P"], 1e3 * opt["P"]
    ax.plot(*P0, **INITIAL, label="initial")
    ax.plot(*P1, color="tab:blue", lw=1.8, label=label)
    ax.scatter(
        *P1[:, 0],
        facecolors="none",
        edgecolors="tab:green",
        s=120,
        marker="o",
        linewidths=1.8,
        label="start",
        depthshade=False,
    )
    ax.scatter(*P1[:, -1], color="tab:red", s=22, marker="s", label="end", depthshade=False)
    if len(data.get("points_P", [])):
        ax.scatter(
            *(1e3 * data["points_P"].T),
            color=MARK["color"],
            s=45,
            marker="^",
            label="waypoints",
            depthshade=False,
        )
    both = np.concatenate([P0, P1], axis=1)
    lo, hi = both.min(axis=1), both.max(axis=1)
    pad = 0.08 * max(float((hi - lo).max()), 1e-3)
    for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):  # fitted to the data
        setter(lo[k] - pad, hi[k] + pad)
    ax.set_box_aspect(
        tuple(np.maximum(hi - lo + 2 * pad, 1e-9)), zoom=0.8
    )  # room for labels and ticks
    ax.set_xlabel("x_P [mm]", labelpad=4)
    ax.set_ylabel("y_P [mm]", labelpad=4)
    ax.set_zlabel("z_P [mm]", labelpad=4)
    ax.set_title(f"Path of the platform centre P, {label}, {title}")
    return legend_room(fig, [ax], 5, xlabel=False, left=0.0, right=0.95, top=0.95)


def ga_history_figure(data: dict[str, Any]) -> Any:
    """The GA's best and mean f per generation on a log axis (the first generation's mean
    would flatten the rest).
    """
    hist, title = data["ga_history"], data["title"]
    fig, ax = new_axes(6.4, 4.4)
    best, mean = np.asarray(hist["best_f"], dtype=float), np.asarray(hist["mean_f"], dtype=float)
    gens = np.arange(1, len(best) + 1)
    ax.plot(gens, best, lw=1.8, label="best f")
    ax.plot(gens, mean, "--", label="mean f of the feasible individuals")
    both = np.concatenate([best, mean])
    both = both[np.isfinite(both)]
    if not both.size or both.min() > 0:
        ax.set_yscale("log")
    else:  # f <= 0 somewhere: logarithmic away from zero
        ax.set_yscale(
            "symlog", linthresh=max(float(np.abs(both[both != 0]).min(initial=1.0)), 1e-9)
        )
    ax.set_xlabel("generation [-]")
    ax.set_ylabel("f [-]")
    ax.set_title(f"GA convergence, {title}")
    return legend_room(fig, [ax], 2, left=0.12, right=0.97, top=0.93)


#: zlib level of the PNG files: the same pixels as the default 6 in about 0.7 of the
#: encoding time, files about 8 % larger.
PNG_COMPRESSION = 3


def _save(fig: Any, path: Path) -> Path:
    """Write ``fig`` at the project's resolution."""
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    return path


def motor_figure(data: dict[str, Any]) -> Any:
    """Current and voltage per leg over time: the initial trajectory's (with motors), the
    plan's, the current and voltage limits (labelled), the waypoints; a matplotlib Figure.
    """
    motor, t, lim = data["motor"], data["optimal"]["t"], data["motor_limits"]
    ini, t0 = data.get("motor_initial"), data["initial"]["t"]
    fig, axes = new_axes(8.0, 6.8, 3, 2)
    for i in range(3):
        for j, (key, name) in enumerate((("current", "I"), ("voltage", "U"))):
            ax = axes[i, j]
            peak = float(np.abs(motor[key][i]).max())
            if ini is not None:
                ax.plot(t0, ini[key][i], **INITIAL, label="initial")
                peak = max(peak, float(np.abs(ini[key][i]).max()))
            ax.plot(t, motor[key][i], color=LEG_COLORS[i], lw=1.6, label=data["label"])
            v = float(lim[key][i])
            limit_lines(ax, [-v, v], peak, key, QUANTITY_UNITS[name])
            marks(ax, data)
            ax.set_ylabel(quantity_label(name, f"{name}_{i + 1}"))
    axes[0, 0].set_title("Motor current")
    axes[0, 1].set_title("Motor voltage")
    for ax in axes[-1]:
        ax.set_xlabel(quantity_label("t"))
    fig.suptitle(f"Motors, {data['label']}, {data['title']}", fontsize=10)
    return legend_room(
        fig, axes.ravel(), 3, left=0.1, right=0.98, top=0.91, hspace=0.12, wspace=0.32
    )
