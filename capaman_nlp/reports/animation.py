"""A picture of the motion: the mechanism moving through a plan, as an animated GIF.

One 3-D panel in millimetres with both motions on one clock: the plan in the legs'
colours, the initial trajectory in grey dashes (each holds its end pose once it is over),
and the path of the platform centre P of each so far. Drawn from the closed-form
kinematics: the base triangle, per leg the crank and the follower (the parallelogram's
moving sides), the coupler, the bar riding its slider up to the spherical joint H_i, and
the platform triangle H_1 H_2 H_3.

Playback is slowed by a whole factor stated in the caption of every frame (``slow``;
by default the one that makes the longer motion last about :data:`PLAYBACK_S` seconds):
frame k shows t = k / (fps slow). The artists are made once and moved frame to frame,
so a GIF takes about a second to write, not the 10 s of clearing and redrawing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..model.kinematics import E3, N_AXES, T_AXES, U_AXES, platform_pose
from ..model.timeline import Timeline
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


PLAYBACK_S = 3.0  # s of playback for the longer motion, by default
FPS = 10  # frames per second of playback: 100 ms, a whole number of the GIF's 10 ms ticks
BONES = (("A", "At"), ("D", "Dt"), ("At", "Dt"), ("foot", "H"))


def slow_motion(duration: float, fps: int = FPS, playback: float = PLAYBACK_S) -> int:
    """The whole slow-motion factor that plays ``duration`` [s] in about ``playback`` [s]."""
    return max(1, int(round(playback / duration)))


def _states(problem: Any, plan: Timeline, times: np.ndarray) -> list[dict[str, np.ndarray]]:
    alpha = plan.states(np.clip(times, 0.0, plan.total))[0]
    return [mechanism_points(problem, alpha[:, k]) for k in range(len(times))]


def _lines(ax: Any, style: dict[str, Any], colors: tuple[str, ...]) -> dict[str, Any]:
    """The artists of one mechanism: base, 4 bones per leg, platform, the trace of P."""
    out = {
        "base": ax.plot([], [], [], color="0.6", lw=1.0)[0],
        "platform": ax.plot(
            [], [], [], color="k" if style["ls"] == "-" else "0.5", lw=2.0, ls=style["ls"]
        )[0],
        "trace": ax.plot([], [], [], color=style["trace"], lw=1.2, ls=style["ls"])[0],
    }
    for i in range(3):
        for a, b in BONES:
            out[f"{i}{a}{b}"] = ax.plot(
                [], [], [], color=colors[i], lw=style["lw"], ls=style["ls"]
            )[0]
    return out


def _move(lines: dict[str, Any], st: dict[str, np.ndarray], trace: np.ndarray) -> None:
    mm = {key: 1e3 * v for key, v in st.items()}
    lines["base"].set_data_3d(*np.vstack([mm["O"], mm["O"][:1]]).T)
    lines["platform"].set_data_3d(*np.vstack([mm["H"], mm["H"][:1]]).T)
    lines["trace"].set_data_3d(*trace.T)
    for i in range(3):
        for a, b in BONES:
            lines[f"{i}{a}{b}"].set_data_3d(*np.vstack([mm[a][i], mm[b][i]]).T)


def animate(
    sol: Solution,
    path: Path,
    frames: int | None = None,
    fps: int = FPS,
    slow: int | None = None,
    dpi: int = 80,
) -> Path:
    """Write the GIF of ``sol`` (the plan over its initial trajectory) to ``path``.

    The still parts (axes in mm, title) are drawn once; each frame draws only the moving
    lines and the clock on a transparent canvas laid over them, and Pillow writes the GIF
    with one palette for all frames.

    Args:
        frames: how many frames (default: the whole of the longer motion at ``fps``
            frames per second of playback, slowed ``slow`` times); fps: playback rate;
        slow: slow-motion factor (default :func:`slow_motion` of the longer motion).
    """
    use_style()
    from matplotlib import font_manager
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image, ImageDraw, ImageFont

    pr = sol.problem
    T = max(pr.initial_path.total, sol.travel_time)
    slow = slow or slow_motion(T, fps)
    frames = frames or int(np.ceil(T * fps * slow)) + 1
    times = np.linspace(0.0, T, frames) if frames > 1 else np.zeros(1)
    runs = [
        (
            _states(pr, pr.initial_path, times),
            {"ls": "--", "lw": 1.0, "trace": "0.5"},
            ("0.55",) * 3,
        ),
        (_states(pr, sol.path, times), {"ls": "-", "lw": 1.6, "trace": "tab:red"}, LEG_COLORS),
    ]
    fig = Figure(figsize=(5.6, 4.6), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    allp = (
        np.concatenate(
            [
                np.vstack([st[k] for k in ("O", "A", "D", "At", "Dt", "foot", "H")])
                for sts, _, _ in runs
                for st in sts
            ]
        )
        * 1e3
    )
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    ax.set(
        xlim=(lo[0], hi[0]),
        ylim=(lo[1], hi[1]),
        zlim=(0.0, hi[2]),
        xlabel="x [mm]",
        ylabel="y [mm]",
        zlabel="z [mm]",
    )
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], hi[2]))
    title = fig.suptitle(
        f"{pr.name}, {sol.model} model ({sol.status.value}):\nplan (colour) over the initial "
        "trajectory (grey, dashed)"
    )
    canvas.draw()  # the still parts, once
    still = Image.fromarray(np.asarray(canvas.buffer_rgba()).copy())
    ax.set_axis_off()  # the same projection, nothing but lines
    title.set_visible(False)
    fig.patch.set_alpha(0.0)
    ax.patch.set_alpha(0.0)
    artists = [_lines(ax, style, colors) for _, style, colors in runs]
    traces = [np.array([1e3 * st["P"] for st in sts]) for sts, _, _ in runs]
    font = ImageFont.truetype(font_manager.findfont("DejaVu Sans"), int(round(9 * dpi / 72)))
    images = []
    for k in range(frames):
        for lines, (sts, _, _), trace in zip(artists, runs, traces):
            _move(lines, sts[k], trace[: k + 1])
        canvas.draw()
        frame = Image.alpha_composite(
            still, Image.fromarray(np.asarray(canvas.buffer_rgba()))
        ).convert("RGB")
        ImageDraw.Draw(
            frame
        ).text(  # the clock, by Pillow: matplotlib's text layout cost 30 ms a frame
            (frame.width // 2, frame.height - 4),
            f"t = {times[k]:.3f} s (plan {sol.travel_time:.3f} s, initial "
            f"{pr.initial_path.total:.3f} s); slow motion x{slow}, {fps} frames/s",
            fill="black",
            font=font,
            anchor="mb",
        )
        images.append(frame)
    palette = images[-1].quantize(colors=64)  # every colour is on the last frame
    gif = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    gif[0].save(path, save_all=True, append_images=gif[1:], duration=int(round(1000 / fps)), loop=0)
    return path
