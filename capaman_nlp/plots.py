"""Figures of a solution (matplotlib, Agg): the paper's Figs 3-6 and two more.

torques.png (Figs 3/5: tau_i(t), initial vs optimal), path.png (Figs 4/6: 3-D path of P),
angles.png (alpha_i(t) with the limits), jerk.png (alpha_i'''(t) with +-J).
Every axis carries its unit.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .verify import fine_grid, sample

if TYPE_CHECKING:
    from .solve import Solution

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def solution_figures(sol: "Solution", directory: Path, dpi: int = 110) -> list[Path]:
    """Write the four figures of ``sol`` into ``directory``; returns their paths."""
    plt = _pyplot()
    pr, model = sol.problem, sol.model
    T0 = pr.trajectory.initial_time
    ini = sample(pr, model, pr.initial_control_points_rad, T0, fine_grid(T0))
    opt = sample(pr, model, sol.control_points, sol.travel_time, fine_grid(sol.travel_time))
    title = f"{pr.name}, {model} model"
    out = []

    fig, axes = plt.subplots(3, 1, figsize=(6.4, 7.0), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(ini["t"], ini["tau"][i], "--", color="0.4", label="initial")
        ax.plot(opt["t"], opt["tau"][i], color=LEG_COLORS[i], label="optimal")
        lo, hi = pr.torque_limits[i]
        for v in (lo, hi):
            if np.isfinite(v) and abs(v) < 3 * max(np.abs(ini["tau"]).max(), np.abs(opt["tau"]).max()):
                ax.axhline(v, color="r", lw=0.8, ls=":")
        ax.set_ylabel(f"tau_{i + 1} [N m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(f"Actuator torques, {title}")
    axes[-1].set_xlabel("t [s]")
    out.append(_save(fig, directory / "torques.png", dpi))

    fig = plt.figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*(1e3 * ini["P"]), "--", color="0.4", label="initial")
    ax.plot(*(1e3 * opt["P"]), color="tab:blue", label="optimal")
    ax.scatter(*(1e3 * opt["P"][:, [0, -1]]), color="k", s=12)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"Path of the platform centre P, {title}", fontsize=9)
    ax.legend(fontsize=8)
    out.append(_save(fig, directory / "path.png", dpi))

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    lim = pr.limits.alpha_deg
    for i in range(3):
        ax.plot(ini["t"], np.degrees(ini["alpha"][i]), "--", color=LEG_COLORS[i], alpha=0.5)
        ax.plot(opt["t"], np.degrees(opt["alpha"][i]), color=LEG_COLORS[i], label=f"alpha_{i + 1}")
        for v in lim[i]:
            ax.axhline(v, color=LEG_COLORS[i], lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("crank angle [deg]")
    ax.set_title(f"Crank angles (dashed: initial, dotted: limits), {title}", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    out.append(_save(fig, directory / "angles.png", dpi))

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for i in range(3):
        ax.step(ini["t"], ini["jerk"][i], "--", where="post", color=LEG_COLORS[i], alpha=0.5)
        ax.step(opt["t"], opt["jerk"][i], where="post", color=LEG_COLORS[i], label=f"leg {i + 1}")
    for v in (sol.optimal.J, -sol.optimal.J):
        ax.axhline(v, color="k", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("jerk [rad/s^3]")
    ax.set_title(f"Jerk (dashed: initial, dotted: +-J optimal), {title}", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    out.append(_save(fig, directory / "jerk.png", dpi))
    return out


def _save(fig, path: Path, dpi: int) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path
