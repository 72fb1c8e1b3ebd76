"""The limits that bind at an IPOPT solution: at their bound and with a real multiplier.

A limit is reported active only when both hold: its slack is within ``SLACK_TOL`` (in the
constraint's own scaled units, that is relative to the limit's size) and its multiplier
exceeds ``ACTIVE_TOL``. An interior-point solution leaves multipliers of about mu / slack
on inactive limits; a time limit at Tt = 0.388 s < 0.4 s with a multiplier of 2e-7 was
once listed as active while the jerk bound that really bound was not.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.timeline import segment_starts
from ..records import ActiveConstraint
from ..transcription import NLP

ACTIVE_TOL = 1e-7  # |multiplier| below which a constraint is inactive
SLACK_TOL = 1e-6  # scaled distance to the bound within which a constraint is at it

#: group -> (problem key of its limit, kind, unit of df/dlimit, key has a per-leg index)
_GROUPS = {
    "torque": ("limits.torque", "torque", "1/(N m)", True),
    "stroke": ("geometry.stroke", "stroke", "1/m", False),
    "reach": ("reach", "reach", "1", False),
    "velocity": ("limits.velocity", "velocity", "1/(rad/s)", True),
    "acceleration": ("limits.acceleration", "acceleration", "1/(rad/s^2)", True),
    "jerk_limit": ("limits.jerk", "jerk", "1/(rad/s^3)", True),
    "current": ("actuators.limits.current", "current", "1/A", True),
    "voltage": ("actuators.limits.voltage", "voltage", "1/V", True),
    "motor_torque": ("actuators.limits.motor_torque", "motor_torque", "1/(N m)", True),
}
#: Groups bounded by one magnitude, -limit <= g <= limit: relaxing the limit lowers f* on
#: either side, so df*/d(limit) = -|multiplier| / scale.
_MAGNITUDES = ("velocity", "acceleration", "jerk_limit", "current", "voltage", "motor_torque")


def _task_active(
    nlp: NLP, r: dict[str, Any], bounds: tuple[np.ndarray, ...]
) -> list[tuple[float, ActiveConstraint]]:
    """A task's binding passage-time windows [s], total time [s] and crank box of derived
    control points [rad] (df*/d(limit) as for the other groups).
    """
    if not nlp.task:
        return []
    _, _, lbg, ubg = bounds
    lam_g, g = np.array(r["lam_g"]).ravel(), np.array(r["g"]).ravel()
    pts, out = nlp.problem.task_points, []
    for group in ("window", "task_time", "hull"):
        gs = nlp.groups.slice(group)
        cols = nlp.groups.entries[group][1][1]
        for idx in range(gs.start, gs.stop):
            lam = float(lam_g[idx])
            if abs(lam) <= ACTIVE_TOL or not _at_bound(g[idx], lbg[idx], ubg[idx], lam):
                continue
            hi, (i, j) = ("1" if lam > 0 else "0"), divmod(idx - gs.start, max(cols, 1))
            if group == "window":
                name, where, unit, t = (
                    f"{pts[j + 1].key.rsplit('.', 1)[0]}.time_s.{hi}",
                    pts[j + 1].key,
                    "1/s",
                    float(g[idx]),
                )
            elif group == "task_time":
                name, where, unit, t = f"limits.time.{hi}", "the whole task", "1/s", float(g[idx])
            else:
                name, where, unit, t = (
                    f"limits.alpha_deg.{i}.{hi}",
                    "a control point next to a waypoint",
                    "1/rad",
                    0.0,
                )
            out.append(
                (
                    t,
                    ActiveConstraint(
                        name=name,
                        kind=group,
                        leg=i + 1 if group == "hull" else None,
                        side=_side(lam),
                        where=where,
                        multiplier=lam,
                        df_dlimit=-lam,
                        unit=unit,
                    ),
                )
            )
    return out


def _side(lam: float) -> str:
    return "hi" if lam > 0 else "lo"


def _at_bound(value: float, lo: float, hi: float, lam: float) -> bool:
    bound = hi if lam > 0 else lo
    return bool(np.isfinite(bound) and abs(value - bound) <= SLACK_TOL * max(1.0, abs(bound)))


def _control_point(nlp: NLP, j: int) -> str:
    """Where free control point j (of all segments, in order) sits: its index in its spline."""
    if not nlp.task or nlp.segments is None:
        return f"control point {j + nlp.fixed_ends}"
    for k, ((left, _), nf) in enumerate(zip(nlp.segments.ends, nlp.segments.free)):
        if j < nf:
            return f"segment {k + 1}, control point {left + j}"
        j -= nf
    raise IndexError(j)


def _variable_active(
    nlp: NLP,
    lam_x: np.ndarray,
    x: np.ndarray,
    lbx: np.ndarray,
    ubx: np.ndarray,
    jerk_max: float | None,
) -> list[ActiveConstraint]:
    """Binding bounds on the decision variables: crank limits of free control points [rad],
    the travel time of a single move [s], the epsilon bound on J.
    """
    out: list[ActiveConstraint] = []
    b = nlp.blocks
    sl = b.slice("cp")
    nfree = b.entries["cp"][1][1]
    for k in range(sl.start, sl.stop):
        lam = lam_x[k]
        if abs(lam) > ACTIVE_TOL and _at_bound(x[k], lbx[k], ubx[k], lam):
            i, j = divmod(k - sl.start, nfree)
            out.append(
                ActiveConstraint(
                    name=f"limits.alpha_deg.{i}.{'1' if lam > 0 else '0'}",
                    kind="crank_angle",
                    leg=i + 1,
                    side=_side(lam),
                    where=_control_point(nlp, j),
                    multiplier=float(lam),
                    df_dlimit=float(-lam),
                    unit="1/rad",
                )
            )
    k = b.slice("Tt").start
    lam = float(lam_x[k])
    if not nlp.task and abs(lam) > ACTIVE_TOL and _at_bound(x[k], lbx[k], ubx[k], lam):
        out.append(
            ActiveConstraint(
                name=f"limits.time.{'1' if lam > 0 else '0'}",
                kind="time",
                leg=None,
                side=_side(lam),
                where="Tt",
                multiplier=lam,
                df_dlimit=-lam,
                unit="1/s",
            )
        )
    k = b.slice("J").start
    lam = float(lam_x[k])
    if jerk_max is not None and lam > ACTIVE_TOL and _at_bound(x[k], lbx[k], ubx[k], lam):
        J0 = jerk_max / ubx[k]  # the bound is jerk_max / J0 on J / J0
        out.append(
            ActiveConstraint(
                name="epsilon.jerk",
                kind="jerk",
                leg=None,
                side="hi",
                where="max over spans",
                multiplier=lam,
                df_dlimit=-lam / J0,
                unit="1/(rad/s^3)",
            )
        )
    return out


def active_constraints(
    nlp: NLP,
    r: dict[str, Any],
    x: np.ndarray,
    bounds: tuple[np.ndarray, ...],
    jerk_max: float | None = None,
    dwells: np.ndarray | None = None,
) -> list[ActiveConstraint]:
    """Limits binding at the solution with df*/d(limit) in SI units (-multiplier / scale).

    ``bounds`` = (lbx, ubx, lbg, ubg) of the solve; ``jerk_max`` the epsilon bound on J, if
    any. A positive ``df_dlimit`` means raising that limit raises f* (typical of a lower
    bound); relaxing an upper bound by one unit lowers f* by ``-df_dlimit``. Path limits
    are listed in time order; ``dwells`` [s] are those of the problem solved (a parameter,
    so they may differ from the built problem's), for the times of a task's limits.
    """
    lbx, ubx, lbg, ubg = bounds
    lam_x = np.array(r["lam_x"]).ravel()
    out = _variable_active(nlp, lam_x, x, lbx, ubx, jerk_max)
    times = np.asarray(x[nlp.blocks.slice("Tt")], dtype=float)
    starts = segment_starts(times, nlp.problem.dwells if dwells is None else dwells)
    timed = _task_active(nlp, r, bounds) + _path_active(nlp, r, (lbg, ubg), times, starts)
    out += [c for _, c in sorted(timed, key=lambda tc: tc[0])]
    return out


def _when(nlp: NLP, times: np.ndarray, starts: np.ndarray, group: str, j: int) -> tuple[float, str]:
    """Time [s] and description of column j of a path group (segment after segment)."""
    per = nlp.spline.n - 3 if group == "jerk_limit" else len(nlp.points)
    k, jj = divmod(j, per)
    u = nlp.spline.breakpoints[jj] if group == "jerk_limit" else nlp.points[jj]
    t = float(starts[k] + u * times[k])
    seg = f"segment {k + 1}, " if nlp.task else ""
    return t, (f"{seg}span {jj + 1}" if group == "jerk_limit" else f"{seg}t = {t:.4f} s")


def _path_name(key: str, group: str, i: int, hi: str, per_leg: bool) -> str:
    """The problem key of a path limit: per leg and bound, per bound, per leg, or one."""
    if group == "torque":
        return f"{key}.{i}.{hi}"
    if group == "stroke":
        return f"{key}.{hi}"
    return f"{key}.{i}" if per_leg else key


def _path_active(
    nlp: NLP,
    r: dict[str, Any],
    bounds_g: tuple[np.ndarray, np.ndarray],
    times: np.ndarray,
    starts: np.ndarray,
) -> list[tuple[float, ActiveConstraint]]:
    """Binding path limits (torque, stroke, reach, rates, motors) with their times [s]."""
    lbg, ubg = bounds_g
    lam_g, g = np.array(r["lam_g"]).ravel(), np.array(r["g"]).ravel()
    timed: list[tuple[float, ActiveConstraint]] = []
    for group, (key, kind, unit, per_leg) in _GROUPS.items():
        if group not in nlp.groups.entries:  # the motor groups exist only with actuators
            continue
        gs = nlp.groups.slice(group)
        cols = nlp.groups.entries[group][1][1]
        machines, per = nlp.columns(group)  # the machines' columns, one after another
        scale = nlp.scales.get(group, np.ones(3))
        for idx in range(gs.start, gs.stop):
            lam = float(lam_g[idx])
            if abs(lam) <= ACTIVE_TOL or not _at_bound(g[idx], lbg[idx], ubg[idx], lam):
                continue
            i, j = divmod(idx - gs.start, cols)
            hi = "1" if lam > 0 else "0"
            m, j = divmod(j, per)
            t, where = _when(nlp, times, starts, group, j)
            timed.append(
                (
                    t,
                    ActiveConstraint(
                        name=_path_name(key, group, i, hi, per_leg),
                        kind=kind,
                        leg=i + 1,
                        side=_side(lam),
                        where=where,
                        multiplier=lam,
                        unit=unit,
                        df_dlimit=-(abs(lam) if group in _MAGNITUDES else lam) / scale[i],
                        scenario=machines[m] if len(nlp.machines) > 1 else None,
                    ),
                )
            )
    return timed
