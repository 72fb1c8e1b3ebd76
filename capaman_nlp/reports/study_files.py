"""Tables and figures of a sweep (see :mod:`capaman_nlp.studies`), written atomically.

``table.csv`` / ``table.json``: one row per point (its parameters, status, f, E [J],
Tt [s], J [rad/s^3], active constraints, Pareto flag, IPOPT iterations, wall time);
``pareto.png``: E against J (one panel per energy definition), points numbered and coloured
by a swept parameter, non-dominated points ringed, the infeasible ones counted in the title;
``param_<key>.png``: each swept key (a list one figure) against f*, E, Tt and J;
``summary.md``; ``points/`` (the per-point records with control points, for scripts and for
resuming). A study that executes its plans (``execution.*`` keys) adds each row's
``exec.* [unit]`` columns (or its ``execution_error``), a table of them in ``summary.md``, and
draws an ``execution.*`` key against the first four.
"""

from __future__ import annotations

import csv
import shutil
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..problem import problem_from_dict
from ..units import QUANTITY_UNITS, key_label
from .output import atomic_dir, dump_json
from .plot_worker import PlotWorker, draw
from .robustness_files import nominal_row, robustness_figure, robustness_lines
from .safety import MARKERS
from .solution_files import time_reference_words
from .study_compare import plans_compared
from .style import legend_room


def flat_point(point: dict[str, Any]) -> dict[str, Any]:
    """Parameters of a point as scalar columns (lists become key.0, key.1, ...); a value
    that is not a number (an invalid point's) is kept as its text.
    """
    out: dict[str, Any] = {}
    for k, v in point.items():
        if isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                out[f"{k}.{i}"] = _scalar(x)
        else:
            out[k] = _scalar(v)
    return out


def _scalar(x: Any) -> Any:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)[:200]
    return float(x)


def _fmt(x: Any) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)


#: Units of a study's execution settings (``execution.<name>``;
#: ``execution.perturb.<key>`` has its key's).
EXECUTION_UNITS = {
    "bandwidth": "Hz",
    "damping": "-",
    "kp": "N m/rad",
    "kd": "N m s/rad",
    "control_rate": "Hz",
    "noise_deg": "deg",
    "settle": "s",
    "dt": "s",
    "cycles": "-",
    "seed": "-",
    "control": "-",
    "mechanism": "-",
}
SUMMARY_EXEC_COLUMNS = 7  # execution columns in summary.md's table (table.csv has them all)


def swept_label(key: str) -> str:
    """An axis label for a swept key, an ``execution.*`` key's unit included."""
    if key.startswith("execution.perturb."):
        return f"model error {key_label(key[len('execution.perturb.') :])}"
    if key.startswith("execution."):
        return f"{key} [{EXECUTION_UNITS.get(key[len('execution.') :].split('.')[0], '-')}]"
    return key_label(key)


#: Columns of plans with motors (:func:`capaman_nlp.studies.runner`): net supply energy,
#: absolute mechanical work, peak current.
MOTOR_ROW_UNITS = {"E_supply": "J", "E_mech_abs": "J", "I_peak": "A"}


def table_row(r: dict[str, Any]) -> dict[str, Any]:
    """One point as a row of ``table.csv``: flat, the swept keys as columns, units in the names."""
    return {
        "index": r["index"],
        **flat_point(r["point"]),
        "status": r["status"],
        "ok": r["ok"],
        "f": r["f"],
        "E [J]": r["E"],
        "Tt [s]": r["Tt"],
        "J [rad/s^3]": r["J"],
        **{f"{k} [{u}]": r[k] for k, u in MOTOR_ROW_UNITS.items() if k in r},
        "active": ";".join(r["active"]),
        "pareto": r.get("pareto", False),
        "iterations": r["iterations"],
        "wall_s": r["wall_s"],
        "start": r["start"],
        **nominal_row(r),
        **r.get("execution", {}),
        **({"execution_error": r["execution_error"]} if "execution_error" in r else {}),
    }


def table_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The printable table (no control points)."""
    return [table_row(r) for r in rows]


class StudyRow(dict[str, Any]):
    """A point of a sweep: the journal record (``point``, ``status``, ``ok``, ``f``, ``E``
    [J], ``Tt`` [s], ``J`` [rad/s^3], ``active``, ``pareto``, ``control_points_rad``, ...);
    :meth:`to_row` gives the same flat columns as ``table.csv``. ``journaled``: taken from
    the journal of an earlier run rather than solved by this one.
    """

    journaled: bool = False

    def to_row(self) -> dict[str, Any]:
        """The ``table.csv`` row of this point (swept keys as dotted-key columns)."""
        return table_row(self)


def write_study(
    study: dict[str, Any],
    rows: Sequence[dict[str, Any]],
    out: Path,
    work: Path,
    wall: float,
    worker: PlotWorker | None = None,
    plots: bool = True,
    reused: int = 0,
) -> Path:
    """Replace ``out`` with the study's table, figures (if ``plots``), summary and point
    records; the figures are drawn by ``worker`` (a :class:`~.plot_worker.PlotWorker`) when given.
    ``reused``: points taken from the journal of an earlier run (``wall`` [s] is this run's).
    """
    table = table_rows(rows)
    with atomic_dir(out, MARKERS["sweep"]) as tmp:
        with open(tmp / "table.csv", "w", newline="") as fh:
            # every row's columns, in order of first appearance: a point may set a list
            # (key.0, key.1, ...) where another sets one value
            w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for row in table for k in row)))
            w.writeheader()
            w.writerows(table)
        (tmp / "table.json").write_text(dump_json(table))
        spec = {k: v for k, v in study.items() if k != "points"}
        (tmp / "study.json").write_text(dump_json({**spec, "points": study["points"]}))
        shutil.copytree(work / "points", tmp / "points")
        degree = int(study["problem"]["trajectory"].get("degree", 3))
        own = [
            r for r in rows if not str(r.get("start", "")).startswith("plan of #")
        ]  # each plan once
        (tmp / "summary.md").write_text(
            summary(study, table, wall, reused) + "\n" + "\n".join(plans_compared(own, degree))
        )
        if plots:
            data = {
                "study": {
                    **{k: study[k] for k in ("name", "model")},
                    "energy": study["problem"].get("objective", {}).get("energy", "absolute"),
                },
                "rows": [dict(r) for r in rows if r.get("ok")],
                "infeasible": sum(1 for r in rows if not r.get("ok")),
            }
            if worker is None:
                render_study(data, tmp)
            else:
                worker.render(data, tmp, renderer=render_study)
    return out


def summary(
    study: dict[str, Any], table: list[dict[str, Any]], wall: float, reused: int = 0
) -> str:
    """``summary.md`` of a study: statuses and the table in Markdown; ``reused`` points came
    from an earlier run's journal, so the rate is over the points solved in this one.
    """
    statuses: dict[str, int] = {}
    for r in table:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    keys = list(
        dict.fromkeys(k for point in study["points"] for k in flat_point(point))
    )  # the swept keys
    lines = [
        f"# Study {study['name']}",
        "",
        f"{len(table)} points, {study['model']} model, mode {study['mode']}, "
        + _timing(len(table), wall, reused),
        "",
        "Status: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
        "",
        _references(study),
        "",
        "| # | "
        + " | ".join(keys)
        + " | status | f | E [J] | Tt [s] | J [rad/s^3] | Pareto | active |",
        "| "
        + " | ".join(["--:"] * (len(keys) + 1))
        + " | :-- | --: | --: | --: | --: | :-: | :-- |",
    ]
    for r in table:
        vals = " | ".join(_fmt(r.get(k, "")) for k in keys)
        lines.append(
            f"| {r['index']} | {vals} | {r['status']} | {r['f']:.4f} | {r['E [J]']:.4g} | "
            f"{r['Tt [s]']:.3f} | {r['J [rad/s^3]']:.1f} | {'x' if r['pareto'] else ''} | "
            f"{r['active']} |"
        )
    return "\n".join(lines + robustness_lines(table, keys) + _executions(table, keys)) + "\n"


def _executions(table: list[dict[str, Any]], keys: list[str]) -> list[str]:
    """summary.md's table of the executions (none for a study that does not execute)."""
    cols = list(dict.fromkeys(k for r in table for k in r if k.startswith("exec.")))[
        :SUMMARY_EXEC_COLUMNS
    ]
    if not cols and not any("execution_error" in r for r in table):
        return []
    lines = [
        "",
        "## Executions",
        "",
        "Each verified plan executed in MuJoCo with its point's execution.* settings "
        "(docs/execution.md); points that differ only in execution.* keys share one plan (start: "
        "plan of #i). Empty: a time that never came. Every column is in table.csv.",
        "",
        "| # | " + " | ".join(keys + cols) + " | error |",
        "| " + " | ".join(["--:"] * (len(keys) + len(cols) + 1)) + " | :-- |",
    ]
    for r in table:
        if any(c in r for c in cols) or "execution_error" in r:
            vals = [_fmt(r.get(k, "")) for k in keys] + [
                "" if r.get(c) is None else _fmt(r[c]) for c in cols
            ]
            lines.append(
                f"| {r['index']} | " + " | ".join(vals) + f" | {r.get('execution_error', '')} |"
            )
    return lines


def _timing(n: int, wall: float, reused: int) -> str:
    """This run's wall time [s] and rate, over the points it solved (not those it reused)."""
    solved = n - reused
    rate = f" ({solved / max(wall, 1e-9):.2f} points/s)" if solved else ""
    if reused == 0:
        return f"{wall:.1f} s wall{rate}."
    return (
        f"{solved} solved in this run, {wall:.1f} s wall{rate}; {reused} taken from the journal of "
        "an earlier run of this study."
    )


def _references(study: dict[str, Any]) -> str:
    ref = study["problem"]["objective"].get("reference") or {}
    if study.get("reference", "base") == "base" and ref:
        return (
            f"References: E0 = {ref['energy']:.6g} J, J0 = {ref['jerk']:.6g} rad/s^3, "
            f"{time_reference_words(problem_from_dict(study['problem']))}, the base problem's, "
            "held fixed for every point (f* compares machines); Pareto flags compare points of one "
            "machine only."
        )
    return "References: each point's own initial trajectory (reference: per-point)."


def render_study(data: dict[str, Any], directory: Path, processes: int = 1) -> list[Path]:
    """``pareto.png`` (E vs J, one panel per energy definition) and one ``param_<key>.png``
    per swept key (a list-valued key is one figure, its components apart), of ``data`` =
    {"study": {name, model, energy}, "rows": the feasible points, "infeasible": how many
    failed}; with ``processes`` = 2 a forked copy draws a share of about equal cost (see
    :func:`~.plot_worker.draw`).
    """
    if not data["rows"]:
        return []
    jobs = [(pareto_figure, "pareto.png")] + [
        (partial(param_figure, key=key), f"param_{key}.png") for key in swept_keys(data["rows"])
    ]
    compared = [
        k
        for k in swept_keys(data["rows"])
        if _numeric(data["rows"], k)
        and any(isinstance(r.get("nominal"), dict) for r in data["rows"])
    ]
    jobs += [(partial(robustness_figure, key=compared[0]), "robustness.png")] if compared else []
    return draw(jobs, data, directory, processes)


def _numeric(rows: Sequence[dict[str, Any]], key: str) -> bool:
    """Every point sets ``key`` to one number."""
    return all(
        isinstance(r["point"].get(key), (int, float)) and not isinstance(r["point"].get(key), bool)
        for r in rows
    )


def swept_keys(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The keys the points set, a list-valued key once (not per component)."""
    return sorted({k for r in rows for k in r["point"]})


def _energy_of(row: dict[str, Any], default: str) -> str:
    return str(row["point"].get("objective.energy", default))


def _colour_key(rows: Sequence[dict[str, Any]]) -> str | None:
    """The first swept key with numeric, varying scalar values (what pareto.png colours by)."""
    for key in sorted(
        {k for r in rows for k in flat_point(r["point"]) if not k.startswith("execution.")}
    ):
        vals = [flat_point(r["point"]).get(key) for r in rows]
        if all(isinstance(v, float) for v in vals) and len(set(vals)) > 1:
            return key
    return None


def pareto_figure(data: dict[str, Any]) -> Any:
    """E against J, one panel per energy definition (``objective.energy``: never two on one
    axis), each point labelled with its index and coloured by the first numeric swept key
    (else by Tt), non-dominated points ringed; the title counts the infeasible points.
    """
    from .figures import new_figure

    study, ok = data["study"], data["rows"]
    default = study.get("energy", "absolute")
    modes = list(dict.fromkeys(_energy_of(r, default) for r in ok))
    ckey = _colour_key(ok)
    cvals = np.array([flat_point(r["point"])[ckey] if ckey else r["Tt"] for r in ok], dtype=float)
    clabel = swept_label(ckey) if ckey else "Tt [s]"
    fig = new_figure(6.4 if len(modes) == 1 else 4.2 * len(modes) + 1.0, 5.0)
    axes = fig.subplots(1, len(modes), squeeze=False)[0]
    sc = None
    for ax, mode in zip(axes, modes):
        rows = [r for r in ok if _energy_of(r, default) == mode]
        E, J = (np.array([r[k] for r in rows], dtype=float) for k in ("E", "J"))
        c = np.array([cv for cv, r in zip(cvals, ok) if _energy_of(r, default) == mode])
        front = np.array([bool(r.get("pareto", False)) for r in rows])
        sc = ax.scatter(
            J, E, c=c, cmap="viridis", s=28, vmin=cvals.min(), vmax=cvals.max(), zorder=3
        )
        if front.any():
            ax.scatter(
                J[front],
                E[front],
                facecolors="none",
                edgecolors="k",
                s=80,
                zorder=4,
                label="non-dominated (E, Tt, J)",
            )
        for r, x, y in zip(rows, J, E):
            ax.annotate(
                f"#{r['index']}", (x, y), xytext=(3, 3), textcoords="offset points", fontsize=6
            )
        ax.ticklabel_format(useOffset=False)  # an offset text would sit on the labels
        for vals, setter in ((J, ax.set_xlim), (E, ax.set_ylim)):
            mid = float(np.mean(vals))
            if np.ptp(vals) < 1e-3 * abs(mid):  # equal values: a readable window, not 1e-13 ticks
                setter(mid - 5e-3 * abs(mid) - 1e-12, mid + 5e-3 * abs(mid) + 1e-12)
        if J.min() > 0 and J.max() / J.min() > 30:
            ax.set_xscale("log")  # weight sweeps with K3 = 0 leave J free: decades apart
        ax.set_xlabel("J [rad/s^3]")
        ax.set_ylabel(f"E [J] (objective.energy: {mode})")
        if len(modes) > 1:
            ax.set_title(f"E = {mode} energy")
    bad = int(data.get("infeasible", 0))
    fig.suptitle(
        f"Trade-off of {study['name']} ({study['model']} model): {len(ok)} feasible points, "
        f"{bad} infeasible not shown",
        fontsize=10,
    )
    h = fig.get_figheight()
    legend_room(
        fig,
        list(axes),
        2,
        left=0.12 if len(modes) == 1 else 0.08,
        right=0.84,
        top=1 - 0.75 / h,
        wspace=0.4,
    )
    box = axes[-1].get_position()
    fig.colorbar(sc, cax=fig.add_axes((0.87, box.y0, 0.02, box.height)), label=clabel)
    return fig


def param_figure(data: dict[str, Any], key: str) -> Any:
    """A swept key against f*, E, Tt and J; a list-valued key's components as separate series
    (an ``execution.*`` key: :func:`execution_figure`).
    """
    from .figures import new_figure
    from .style import LEG_COLORS, LEG_MARKERS

    if key.startswith("execution.") and any("execution" in r for r in data["rows"]):
        return execution_figure(data, key)
    have = [r for r in data["rows"] if key in r["point"]]  # a key only some points set
    values = [r["point"][key] for r in have]
    width = max((len(v) for v in values if isinstance(v, (list, tuple))), default=0)
    series = (
        [
            (
                f"{key}.{c}",
                [v[c] if isinstance(v, (list, tuple)) and c < len(v) else np.nan for v in values],
            )
            for c in range(width)
        ]
        if width
        else [(key, values)]
    )
    fig = new_figure(8.0, 6.0)
    axes = fig.subplots(2, 2, sharex=True).ravel()
    for ax, m in zip(axes, ("f", "E", "Tt", "J")):
        for s, (name, x) in enumerate(series):
            xs = [str(v) for v in x] if any(isinstance(v, str) for v in x) else x
            ax.plot(
                xs,
                [r[m] for r in have],
                LEG_MARKERS[s % 3],
                color=LEG_COLORS[s % 3],
                ms=4,
                label=f"component {name}" if width else None,
            )
        ax.set_ylabel(f"{m}{'*' if m == 'f' else ''} [{QUANTITY_UNITS[m]}]")
    for ax in axes[2:]:
        ax.set_xlabel(key_label(key))
    fig.suptitle(f"{data['study']['name']}: effect of {key_label(key)}", fontsize=10)
    # fixed margins: tight_layout measured every tick label, 0.15 s of each figure
    return legend_room(
        fig, list(axes), 3, left=0.09, right=0.98, top=0.93, wspace=0.25, hspace=0.12
    )


MAX_SERIES = 6


def execution_figure(data: dict[str, Any], key: str) -> Any:
    """An ``execution.*`` key against the first four execution columns (crank error,
    platform error, feedback share, energy spent); one series per value of the other swept
    keys (at most ``MAX_SERIES``, else one), lines joining the points of a series.
    """
    from .figures import new_figure
    from .style import LEG_MARKERS

    have = [r for r in data["rows"] if key in r["point"] and "execution" in r]
    cols = list(dict.fromkeys(c for r in have for c in r["execution"]))[:4]

    def rest(r: dict[str, Any]) -> str:
        return ", ".join(
            f"{k} = {_fmt(v)}"
            for k, v in sorted(flat_point(r["point"]).items())
            if k != key and not k.startswith(key + ".")
        )

    groups: dict[str, list[dict[str, Any]]] = {}
    for r in have:
        groups.setdefault(rest(r), []).append(r)
    if len(groups) > MAX_SERIES:
        groups = {"": have}
    fig = new_figure(8.0, 6.0)
    axes = fig.subplots(2, 2, sharex=True).ravel()
    for ax, col in zip(axes, cols):
        for s, (name, rows) in enumerate(groups.items()):
            x = [r["point"][key] for r in rows]
            xs = [str(v) for v in x] if any(not isinstance(v, (int, float)) for v in x) else x
            y = [np.nan if r["execution"].get(col) is None else r["execution"][col] for r in rows]
            ax.plot(
                xs, y, LEG_MARKERS[s % 3] + "-", color=f"C{s}", ms=4, lw=0.8, label=name or None
            )
        ax.set_ylabel(col)
        vals = np.array([r["execution"].get(col) for r in have], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size and vals.min() > 0 and vals.max() / vals.min() > 100:
            ax.set_yscale("log")  # errors fall as 1/f^2 with the bandwidth: decades apart
    for ax in axes[len(cols) :]:
        ax.set_visible(False)
    for ax in axes[2:]:
        ax.set_xlabel(swept_label(key))
    fig.suptitle(f"{data['study']['name']}: executions against {swept_label(key)}", fontsize=10)
    return legend_room(fig, list(axes), 2, left=0.09, right=0.98, top=0.93, wspace=0.3, hspace=0.12)
