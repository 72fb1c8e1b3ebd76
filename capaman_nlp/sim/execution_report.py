"""What an execution (:mod:`.execution`) writes: a Markdown section and a figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..reports.style import DPI, LEG_COLORS, use_style
from .execution_record import Execution
from .metrics import SETTLE_MM


def _f(x: float | None, spec: str = ".3g") -> str:
    return "-" if x is None else format(x, spec)


def _legs(v: tuple[float, ...], spec: str = ".3g") -> str:
    return " / ".join(format(x, spec) for x in v)


def setup_line(ex: Execution) -> str:
    """One paragraph: what was run, with which controller and which model error."""
    how = {
        "open-loop": "the plan's torques alone (no feedback)",
        "computed-torque": "the plan's torques plus PD feedback on the crank angles and rates",
        "pd": "PD feedback plus the static torque of the planned pose",
    }[ex.control]
    if ex.control == "open-loop":
        gains = ""
    elif ex.bandwidth is not None:
        gains = (
            f"; gains from a {ex.bandwidth:g} Hz bandwidth, damping {ex.damping:g}: Kp = "
            f"{_legs(ex.kp)} N m/rad, Kd = {_legs(ex.kd)} N m s/rad (M_ii = "
            f"{_legs(ex.crank_inertia)} kg m^2, nominal {ex.mechanism} model at the start pose)"
        )
    else:
        gains = f"; gains given: Kp = {_legs(ex.kp)} N m/rad, Kd = {_legs(ex.kd)} N m s/rad"
    fb = (
        (
            f", feedback sampled at {ex.control_rate:.4g} Hz (zero-order hold), sensor noise "
            f"{f'{ex.noise_deg:g} deg (seed {ex.seed})' if ex.noise_deg else 'none'}"
        )
        if ex.control != "open-loop"
        else ""
    )
    cyc = f", {ex.cycles} cycles" if ex.cycles > 1 else ""
    return (
        f"{ex.control}: {how}, on the {ex.mechanism} mechanism, the {ex.plan_model} model's plan "
        f"run continuously over {ex.motion_time:.4f} s{cyc} and {ex.settle_window:g} s more "
        f"holding the end pose; RK4, dt = {ex.dt:.3g} s ({ex.steps} steps){fb}{gains}."
    )


def perturbed_line(ex: Execution) -> str:
    """The model error: each perturbed key, nominal -> simulated (given)."""
    if not ex.perturbed:
        return "Model error: none (the simulated mechanism is the one the plan was made for)."
    parts = [
        f"`{c.key}` {c.nominal} -> {_short(c.value)}"
        + (f" (given {c.given})" if c.given is not None else " (follows)")
        for c in ex.perturbed
    ]
    return "Model error (the plan and its feedforward stay nominal): " + "; ".join(parts) + "."


def _short(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    return str(v)


def _saturation(ex: Execution, i: int) -> str:
    if ex.saturated_s[i] == 0:
        return "0"
    return (
        f"{ex.saturated_s[i]:.4g} ({ex.saturation_max[i]:.3g}, "
        f"{', '.join(ex.saturation_limits[i])})"
    )


def markdown(ex: Execution, heading: str = "##") -> str:
    """The execution's section of ``replay.md``: setup, model error, per-leg table, platform,
    residual motion, and a task's points and dwells.
    """
    L = [
        f"{heading} Execution: {ex.control} on the {ex.mechanism} mechanism",
        "",
        setup_line(ex),
        "",
        perturbed_line(ex),
        "",
        "| leg | crank error RMS / max [deg] | peak torque [N m] | peak feedback [N m] | "
        "feedback effort [N^2 m^2 s] (share) | mechanical energy, executed / plan [J] | "
        "saturated [s] (largest excess [N m], limit) |",
        "| :-- | --: | --: | --: | --: | --: | :-- |",
    ]
    for i in range(3):
        L.append(
            f"| {i + 1} | {ex.alpha_rms_deg[i]:.3g} / {ex.alpha_max_deg[i]:.3g} | "
            f"{ex.peak_torque[i]:.3g} | {ex.peak_feedback[i]:.3g} | "
            f"{ex.feedback_effort[i]:.3g} ({ex.feedback_share[i]:.2g}) | "
            f"{ex.mechanical_energy[i]:.4g} / {ex.mechanical_energy_plan[i]:.4g} | "
            f"{_saturation(ex, i)} |"
        )
    L.append(
        f"| all | {ex.alpha_rms_total_deg:.3g} / {ex.alpha_max_total_deg:.3g} | "
        f"{max(ex.peak_torque):.3g} | {max(ex.peak_feedback):.3g} | "
        f"{ex.feedback_effort_total:.3g} ({ex.feedback_share_total:.2g}) | "
        f"{sum(ex.mechanical_energy):.4g} / {sum(ex.mechanical_energy_plan):.4g} | "
        f"{sum(ex.saturated_s):.4g} |"
    )
    L += [
        "",
        f"Platform: position error RMS / max {ex.platform_rms_mm:.3g} / "
        f"{ex.platform_max_mm:.3g} mm, tilt error RMS / max {ex.tilt_rms_deg:.3g} / "
        f"{ex.tilt_max_deg:.3g} deg; largest loop-closure residual {ex.closure_residual_m:.2e} m.",
    ]
    if ex.diverged_s is not None:
        L += [
            "",
            f"**The simulation diverged at t = {ex.diverged_s:.4g} s** (MuJoCo found the "
            "accelerations unbounded); the numbers hold the last state before it.",
        ]
    if ex.electrical_energy is not None and ex.electrical_energy_plan is not None:
        L += [
            "",
            f"Electrical energy from the supply, executed / plan: {sum(ex.electrical_energy):.4g} "
            f"/ {sum(ex.electrical_energy_plan):.4g} J (legs: {_legs(ex.electrical_energy, '.4g')} "
            f"/ {_legs(ex.electrical_energy_plan, '.4g')} J).",
        ]
    if ex.settle_s is None:
        settled = f"NOT within {SETTLE_MM:g} mm of its end position by the end of the window"
    elif ex.settle_s == 0:
        settled = f"within {SETTLE_MM:g} mm of its end position throughout"
    else:
        settled = (
            f"within {SETTLE_MM:g} mm of its end position from {ex.settle_s:.4g} s "
            "after the motion on"
        )
    rest = (
        ""
        if ex.residual_s is None
        else f" Its residual motion: within {SETTLE_MM:g} mm of where it comes to rest "
        f"{'throughout' if ex.residual_s == 0 else f'from {ex.residual_s:.4g} s on'}, at most "
        f"{ex.residual_peak_mm:.3g} mm from there."
    )
    L += [
        "",
        f"After the motion ({ex.settle_window:g} s holding the end pose): the platform is "
        f"{settled}; peak error in the window {ex.settle_peak_mm:.3g} mm and "
        f"{ex.settle_peak_deg:.3g} deg, {ex.settle_final_mm:.3g} mm at its end.{rest}",
    ]
    return "\n".join(L + _task_tables(ex)) + "\n"


def _task_tables(ex: Execution) -> list[str]:
    if len(ex.waypoints) <= 2 and not ex.dwells:
        return []
    L = [
        "",
        "Error at each point of the task (the step nearest to the time the plan reaches it):",
        "",
        "| cycle | point | t [s] | crank error, legs 1 / 2 / 3 [deg] | P error [mm] |",
        "| --: | --: | --: | :-- | --: |",
    ]
    L += [
        f"| {p.cycle} | {p.point} | {p.t:.4f} | {_legs(p.alpha_error_deg)} | "
        f"{p.platform_error_mm:.3g} |"
        for p in ex.waypoints
    ]
    if ex.dwells:
        L += [
            "",
            "| cycle | dwell at point | from / to [s] | "
            "largest crank error, legs 1 / 2 / 3 [deg] | largest / final P error [mm] |",
            "| --: | --: | :-- | :-- | :-- |",
        ]
        L += [
            f"| {d.cycle} | {d.point} | {d.start:.4f} / {d.end:.4f} | {_legs(d.alpha_max_deg)} | "
            f"{d.platform_max_mm:.3g} / {d.platform_end_mm:.3g} |"
            for d in ex.dwells
        ]
    return L


def figure(ex: Execution, path: Path, title: str) -> None:
    """Tracking error, plan's and applied torque, and feedback torque per leg against t."""
    use_style()
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    s = ex.series
    assert s is not None, "an execution run with keep_series=True"
    fig = Figure(figsize=(6.4, 7.2))
    axes = fig.subplots(3, 1, sharex=True)
    tm = s.t[:-1] + (s.t[1] - s.t[0]) / 2
    for i, color in enumerate(LEG_COLORS):
        axes[0].plot(s.t, np.degrees(s.alpha[i] - s.alpha_ref[i]), "-", color=color, lw=1)
        axes[1].plot(tm, s.plan[i], "--", color=color, lw=1.5)
        axes[1].plot(tm, s.applied[i], "-", color=color, lw=1, alpha=0.8)
        axes[2].plot(tm, s.feedback[i], "-", color=color, lw=1)
    for ax in axes:
        ax.axvline(ex.motion_time, color="0.4", ls=":", lw=1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("crank error [deg]")
    axes[1].set_ylabel("torque [N m]")
    axes[2].set_ylabel("feedback torque [N m]")
    axes[2].set_xlabel("t [s]  (dotted: end of the motion, then the end pose held)")
    handles = [Line2D([], [], color=c, lw=2) for c in LEG_COLORS] + [
        Line2D([], [], color="k", ls="--", lw=1.5),
        Line2D([], [], color="k", ls="-", lw=1),
    ]
    fig.legend(
        handles,
        ["leg 1", "leg 2", "leg 3", "plan", "executed (applied)"],
        fontsize=7,
        ncol=5,
        loc="lower center",
        frameon=False,
    )
    axes[0].set_title(f"{title}: {ex.control}, {ex.mechanism} mechanism", fontsize=9)
    fig.subplots_adjust(left=0.13, right=0.97, top=0.95, bottom=0.12, hspace=0.12)
    fig.savefig(path, dpi=DPI)
