"""A picture of the motion: the mechanism moving through a plan, as an animated GIF.

Two 3-D panels side by side, the initial trajectory and the plan, each drawn from the
closed-form kinematics at ``frames`` equal steps of its own duration: the base triangle,
per leg the crank and the follower (the parallelogram's moving sides), the coupler, the
bar riding its slider up to the spherical joint H_i, the platform triangle H_1 H_2 H_3,
and the path of P so far. matplotlib's animation with the Pillow writer (no new
dependency); about 100 KB for the default 30 frames.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..model.kinematics import E3, N_AXES, T_AXES, U_AXES, platform_pose
from ..model.path import Path as PlanPath
from ..records import Solution
from .style import LEG_COLORS, use_style


def mechanism_points(problem: Any, alpha: np.ndarray) -> dict[str, np.ndarray]:
    """World points [m] of the mechanism at crank angles ``alpha`` (3,) [rad]: per leg
    (3, 3) arrays of crank pivots A, follower pivots D, their tips, slider feet and H.
    """
    g = problem.geometry
    P, R, s = platform_pose(problem, alpha)
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("O", "A", "D", "At", "Dt", "foot", "H")}
    for i in range(3):
        n, t = N_AXES[:, i], T_AXES[:, i]
        e = np.cos(alpha[i]) * t + np.sin(alpha[i]) * E3
        o = g.r_b * n
        out["O"].append(o)
        out["A"].append(o - g.a / 2 * t)
        out["D"].append(o + g.a / 2 * t)
        out["At"].append(o - g.a / 2 * t + g.b * e)
        out["Dt"].append(o + g.a / 2 * t + g.b * e)
        out["foot"].append(o + s[i] * n + g.b * e)
        out["H"].append(P + g.r_p * R @ U_AXES[:, i])
    return {k: np.array(v) for k, v in out.items()} | {"P": P}


def _states(problem: Any, plan: PlanPath, frames: int) -> list[dict[str, np.ndarray]]:
    alpha = plan.states(np.linspace(0.0, plan.total, frames))[0]
    return [mechanism_points(problem, alpha[:, k]) for k in range(frames)]


def animate(sol: Solution, path: Path, frames: int = 30, fps: int = 12) -> Path:
    """Write the GIF of ``sol`` (initial | plan) to ``path``; returns ``path``."""
    use_style()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure

    pr = sol.problem
    runs = [("initial", _states(pr, pr.initial_path, frames), pr.initial_path.total),
            ("plan", _states(pr, sol.path, frames), sol.travel_time)]
    fig = Figure(figsize=(7.2, 3.8))
    axes = [fig.add_subplot(1, 2, k + 1, projection="3d") for k in range(2)]
    allp = np.concatenate([np.vstack([st[k] for k in ("O", "A", "D", "At", "Dt", "foot", "H")])
                           for _, sts, _ in runs for st in sts]) * 1e3
    lo, hi = allp.min(axis=0), allp.max(axis=0)

    def draw(k: int) -> list[Any]:
        for ax, (name, sts, T) in zip(axes, runs):
            ax.cla()
            st = sts[k]
            mm = {key: 1e3 * v for key, v in st.items()}
            ax.plot(*np.vstack([mm["O"], mm["O"][:1]]).T, color="0.5", lw=1.0)
            for i in range(3):
                c = LEG_COLORS[i]
                for a, b in (("A", "At"), ("D", "Dt"), ("At", "Dt"), ("foot", "H")):
                    ax.plot(*np.vstack([mm[a][i], mm[b][i]]).T, color=c, lw=1.6)
            ax.plot(*np.vstack([mm["H"], mm["H"][:1]]).T, color="k", lw=2.0)
            trail = np.array([1e3 * s["P"] for s in sts[:k + 1]])
            ax.plot(*trail.T, color="tab:red", lw=1.2)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(0.0, hi[2])
            ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], hi[2]))
            ax.set_title(f"{name}: t = {k * T / (frames - 1):.3f} / {T:.3f} s")
            ax.set_axis_off()
        return []

    fig.suptitle(f"{pr.name}, {sol.model} model ({sol.status.value}): initial trajectory and plan")
    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=80)
    return path
