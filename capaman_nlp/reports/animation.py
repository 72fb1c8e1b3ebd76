"""A picture of the motion: the mechanism moving through a plan, as an animated GIF.

One 3-D panel in millimetres with both motions on one clock: the plan in the legs'
colours, the initial trajectory in grey dashes (each holds its end pose once it is over),
and the path of the platform centre P of each so far. Drawn from the closed-form
kinematics: the base triangle, per leg the crank and the follower (the parallelogram's
moving sides), the coupler, the bar riding its slider up to the spherical joint H_i, and
the platform triangle H_1 H_2 H_3.

Playback is slowed by a whole factor stated in the caption of every frame (``slow``;
by default the one that makes the longer motion last about :data:`PLAYBACK_S` seconds):
frame k shows t = k / (fps slow).

What a frame costs: the still parts (the 3-D axes, its panes, ticks and labels, the title)
are drawn once by matplotlib, which also fixes the projection; every frame restores that
picture in the same Agg renderer (blitting) and draws over it two line collections per
motion, at the pixels the 3-D axes projects their points to (:func:`project`, all frames
at once: where mplot3d's lines would fall, without 30 of them re-projected and redrawn
each frame). The clock is Pillow's text, the GIF Pillow's with one palette for all frames.
What it costs: ``benchmarks/bench_animation.py`` (docs/performance.md).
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


def _segments(st: dict[str, np.ndarray]) -> np.ndarray:
    """The points [m] of one mechanism's polylines, (:data:`N_POINTS`, 3): the base
    triangle closed, the platform triangle closed, then per leg the two points of each of
    :data:`BONES`.
    """
    return np.vstack(
        [st["O"], st["O"][:1], st["H"], st["H"][:1]]
        + [np.vstack([st[a][i], st[b][i]]) for i in range(3) for a, b in BONES]
    )


N_POINTS = 8 + 2 * 3 * len(BONES)


def project(ax: Any, points: np.ndarray) -> np.ndarray:
    """Display pixels (..., 2) of world points (..., 3) as the drawn 3-D axes ``ax`` puts
    them: its projection ``ax.M``, then its ``transData`` (what mplot3d's Line3D does each
    draw); NaN (a gap in a line, as Line3D masks it) where its perspective would clip.
    """
    flat = points.reshape(-1, 3)
    w = ax.M @ np.vstack([flat.T, np.ones(len(flat))])
    x, y, z = w[:3] / w[3]
    out = ax.transData.transform(np.column_stack([x, y]))
    if np.isfinite(getattr(ax, "_focal_length", np.inf)):  # Line3D clips a perspective
        out[~((-1 <= x) & (x <= 1) & (-1 <= y) & (y <= 1) & (z <= 0))] = np.nan
    return out.reshape(*points.shape[:-1], 2)


def _lines(fig: Any, clip: Any, style: dict[str, Any], colors: tuple[str, ...]) -> list[Any]:
    """The artists of one mechanism, in display pixels, in the order they are drawn: the
    base (a solid line), then one collection of the platform, the trace of P and per leg
    its :data:`BONES`, each segment in its own colour, width and line style, with the caps
    and joins a line of that style has.
    """
    from matplotlib import rcParams
    from matplotlib.collections import LineCollection
    from matplotlib.transforms import IdentityTransform

    kinds = [
        ("k" if style["ls"] == "-" else "0.5", 2.0),
        (style["trace"], 1.2),
        *((colors[i], style["lw"]) for i in range(3) for _ in BONES),
    ]
    cap = rcParams["lines.solid_capstyle" if style["ls"] == "-" else "lines.dash_capstyle"]
    out = [
        LineCollection(
            [],
            colors="0.6",
            linewidths=1.0,
            capstyle=rcParams["lines.solid_capstyle"],
            joinstyle=rcParams["lines.solid_joinstyle"],
        ),
        LineCollection(
            [],
            colors=[c for c, _ in kinds],
            linewidths=[lw for _, lw in kinds],
            linestyles=style["ls"],
            capstyle=cap,
            joinstyle=rcParams[
                "lines.solid_joinstyle" if style["ls"] == "-" else "lines.dash_joinstyle"
            ],
        ),
    ]
    for art in out:
        art.set_transform(IdentityTransform())
        art.set_figure(fig)
        art.set_clip_box(clip)  # as the 3-D axes clips its lines to its box
    return out


def _move(lines: list[Any], pts: np.ndarray, trace: np.ndarray) -> None:
    """Put ``lines`` (:func:`_lines`) at the pixels ``pts`` (:data:`N_POINTS`, 2) of
    :func:`_segments` and the trace ``trace`` (k, 2).
    """
    lines[0].set_segments([pts[0:4]])
    lines[1].set_segments(
        [pts[4:8], trace, *(pts[8 + 2 * j : 10 + 2 * j] for j in range(3 * len(BONES)))]
    )


def render_frames(
    sol: Solution,
    frames: int | None = None,
    fps: int = FPS,
    slow: int | None = None,
    dpi: int = 80,
) -> tuple[list[Any], int]:
    """(the RGB Pillow images of the frames of ``sol``'s GIF, the slow-motion factor); see
    :func:`animate`.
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
    fig.suptitle(
        f"{pr.name}, {sol.model} model ({sol.status.value}):\nplan (colour) over the initial "
        "trajectory (grey, dashed)"
    )
    canvas.draw()  # the still parts, once; it also sets the projection ax.M
    renderer = canvas.get_renderer()
    still = canvas.copy_from_bbox(fig.bbox)
    artists = [_lines(fig, ax.bbox, style, colors) for _, style, colors in runs]
    pixels = [project(ax, 1e3 * np.array([_segments(st) for st in sts])) for sts, _, _ in runs]
    traces = [project(ax, np.array([1e3 * st["P"] for st in sts])) for sts, _, _ in runs]
    font = ImageFont.truetype(font_manager.findfont("DejaVu Sans"), int(round(9 * dpi / 72)))
    images = []
    for k in range(frames):
        canvas.restore_region(still)  # the still picture, then the moving lines over it
        for lines, pts, trace in zip(artists, pixels, traces):
            _move(lines, pts[k], trace[: k + 1])
            for art in lines:
                art.draw(renderer)
        frame = Image.fromarray(np.asarray(renderer.buffer_rgba())).convert("RGB")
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
    return images, slow


def animate(
    sol: Solution,
    path: Path,
    frames: int | None = None,
    fps: int = FPS,
    slow: int | None = None,
    dpi: int = 80,
) -> Path:
    """Write the GIF of ``sol`` (the plan over its initial trajectory) to ``path``: the
    frames of :func:`render_frames` by :func:`write_gif` (the same bytes for the same plan).

    Args:
        frames: how many frames (default: the whole of the longer motion at ``fps``
            frames per second of playback, slowed ``slow`` times); fps: playback rate;
        slow: slow-motion factor (default :func:`slow_motion` of the longer motion).
    """
    images, _ = render_frames(sol, frames, fps, slow, dpi)
    return write_gif(images, path, fps)


def write_gif(images: list[Any], path: Path, fps: int = FPS) -> Path:
    """Write RGB ``images`` as a looping GIF of ``1000 / fps`` ms a frame, in one palette:
    the last frame's 64 colours (every colour is on it), no dithering.
    """
    from PIL import Image

    palette = images[-1].quantize(colors=64)
    gif = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    gif[0].save(path, save_all=True, append_images=gif[1:], duration=int(round(1000 / fps)), loop=0)
    return path
