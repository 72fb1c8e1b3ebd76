"""The figures' process: the figures of :mod:`.figures` drawn on the other core, made ahead
while a solve runs and drawn while the caller writes the other files, in two processes
that take shares of about equal cost.

Why a process: drawing the prototype's figures costs 2.3-2.6 s in one warm process, and
importing and warming up matplotlib about 1.0 s of CPU before that (the import 0.4-0.8 s;
docs/performance.md), none of which the solve needs. :class:`PlotWorker` forks one at the
start of a CLI run (or of a local sweep). While the solve runs on the other core it imports
matplotlib, draws a small figure (fonts, text layout, the 3-D axes, the PNG encoder:
:func:`_warm_up`) and makes the empty figures the solve will need, axes and ticks included
(:func:`prepare`: a fifth of a figure's cost), until its job arrives; a solve with figures
thus imports matplotlib only there (tests/test_imports.py). Given the job, a renderer of
the form ``renderer(data, directory, processes)`` (:func:`render` for a solution's figures,
from plain arrays that pickle), it forks a warm copy of itself and the two draw one share
each (:func:`draw`) while the caller writes the other files (:func:`figures_drawn`).
Without ``fork`` everything is drawn in the caller's process, one figure after another.

The shares: :data:`COST` is each figure's measured cost of drawing and saving, relative to
angles.png (about 0.37 s here); :func:`shares` deals the figures out costliest first, each
to the share whose cost so far is the lower, so the two end within one figure's cost of
each other. A prepared figure is the same figure made earlier: the files are the same
bytes as those drawn in one process (tests/test_figures.py).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..records import Solution
from .figures import PNG_COMPRESSION, Layout, _blank, _jobs, _prepared, _save, figure_data
from .style import DPI, use_style

#: What drawing and saving each figure costs, relative to angles.png (about 0.37 s here),
#: from prepared figures in a warm process (benchmarks/bench_figures.py); a figure not
#: named costs 1.
COST = {
    "motion.png": 2.0,
    "motors.png": 2.1,
    "torques.png": 1.2,
    "jerk.png": 1.1,
    "ga_history.png": 1.1,
    "path.png": 1.0,
    "angles.png": 1.0,
}


def shares(jobs: list[tuple[Any, str]]) -> tuple[list[tuple[Any, str]], list[tuple[Any, str]]]:
    """``jobs`` in two shares of about equal :data:`COST`: the costliest first, each to the
    share that costs less so far.
    """
    out: tuple[list[tuple[Any, str]], list[tuple[Any, str]]] = ([], [])
    load = [0.0, 0.0]
    for job in sorted(jobs, key=lambda j: -COST.get(j[1], 1.0)):
        k = 0 if load[0] <= load[1] else 1
        out[k].append(job)
        load[k] += COST.get(job[1], 1.0)
    return out


def draw(jobs: list[tuple[Any, str]], data: Any, directory: Path, processes: int = 1) -> list[Path]:
    """Save ``fn(data)`` (a matplotlib Figure) as ``directory / name`` for every (fn, name)
    of ``jobs``; with ``processes`` = 2 (and ``fork``), a forked copy of this process draws
    one of two shares of about equal cost (:func:`shares`).
    """
    use_style()
    directory = Path(directory)
    child = 0
    if processes > 1 and len(jobs) > 1 and hasattr(os, "fork"):
        mine, theirs = shares(jobs)
        child = os.fork()
        if child == 0:  # the copy: its share, then leave at once
            code = 0
            try:
                for fn, name in theirs:
                    _save(fn(data), directory / name)
            except BaseException:
                code = 1
            os._exit(code)
    else:
        mine = jobs
    for fn, name in mine:
        _save(fn(data), directory / name)
    if child and os.waitpid(child, 0)[1] != 0:
        raise RuntimeError("a figure failed to render in the forked copy")
    return [directory / name for _, name in jobs]


def render(data: dict[str, Any], directory: Path, processes: int = 1) -> list[Path]:
    """Write the figures of ``data`` (see :func:`~.figures.figure_data`) into ``directory``;
    with ``processes`` = 2 (and ``fork``), a forked copy of this process draws a share of
    about equal cost (:func:`shares`).
    """
    return draw(_jobs(data), data, directory, processes)


#: What :func:`prepare` makes by default (layouts the figures of :mod:`.figures` ask
#: :func:`~.figures.new_axes` for), the likeliest first: torques and jerk share one layout,
#: motion and motors another.
PREPARED: tuple[Layout, ...] = (
    (6.4, 6.8, 3, 1, None),
    (6.4, 6.8, 3, 1, None),
    (8.0, 6.8, 3, 2, None),
    (6.4, 6.0, 1, 1, "3d"),
    (6.4, 5.2, 1, 1, None),
    (8.0, 6.8, 3, 2, None),
    (6.4, 4.4, 1, 1, None),
)
#: Ticks made ahead on each axis of a prepared figure: more than any axis here shows
#: (matplotlib draws the first as many as it needs and leaves the rest).
PREPARED_TICKS = 12


def prepare(
    layouts: tuple[Layout, ...] = PREPARED, stop: Callable[[], bool] = lambda: False
) -> int:
    """Make the figures of ``layouts`` ahead, for :func:`~.figures.new_axes`: the axes and
    :data:`PREPARED_TICKS` ticks on each of their axes, until ``stop()`` says the work is
    there; returns how many were made.
    """
    use_style()
    for k, layout in enumerate(layouts):
        if stop():
            return k
        fig, axes = _blank(layout)
        for ax in np.atleast_1d(axes).ravel():
            for axis in (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", None)):
                if axis is not None:
                    axis.get_major_ticks(PREPARED_TICKS)
        _prepared.setdefault(layout, []).append((fig, axes))
    return len(layouts)


def discard_prepared() -> None:
    """Forget the figures :func:`prepare` made (tests: draw fresh ones again)."""
    _prepared.clear()


def solution_figures(sol: Solution, directory: Path, worker: PlotWorker | None = None) -> None:
    """Write the figures of ``sol``, in ``worker`` when one is given."""
    with figures_drawn(sol, directory, worker):
        pass


@contextmanager
def figures_drawn(
    sol: Solution, directory: Path, worker: PlotWorker | None = None
) -> Iterator[None]:
    """The figures of ``sol`` drawn into ``directory`` while the body writes the other
    files: by ``worker`` (waited for on leaving; given up if the body fails), or here,
    after the body, without one.
    """
    data = figure_data(sol)
    if worker is None:
        yield
        render(data, directory)
        return
    worker.start(data, directory)
    try:
        yield
    except BaseException:
        worker.abandon()
        raise
    worker.wait()


def _warm_up() -> None:
    """Pay for what every figure needs once: matplotlib's import, the fonts, text layout,
    the 3-D axes and the PNG encoder.
    """
    import io

    use_style()
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 2))
    ax = fig.add_subplot(projection="3d")
    ax.plot([0, 1], [0, 1], [0, 1], label="x")
    ax.set_xlabel("x [mm]")
    ax.legend()
    fig.savefig(io.BytesIO(), format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})


def _serve(conn: Any, parent_end: Any) -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    parent_end.close()  # our copy of it: the parent's death must reach recv() as EOF
    _warm_up()  # the point of the worker: done while the parent still solves
    prepare(stop=conn.poll)  # and the empty figures, until the job (or EOF) is there
    try:
        job = conn.recv()
    except EOFError:  # the parent died (or was killed) before it sent a job
        return
    if job is None:
        return
    try:
        job[0](job[1], job[2], processes=2)  # two cores: the solve is over by now
        conn.send(None)
    except BaseException as exc:  # reported to the parent, which re-raises
        conn.send(repr(exc))


class PlotWorker:
    """A forked helper process that imports matplotlib at once, prepares the figures of a
    solution (:func:`prepare`) and renders one job: a solution's figures (:func:`render`)
    or any ``renderer(data, directory, processes)`` of the same form, such as a study's.

    Falls back to rendering in-process where ``fork`` is unavailable.
    """

    def __init__(self) -> None:
        self._proc: Any = None
        self._job: tuple[Any, Any, Path] | None = None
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
        self.start(data, directory, renderer)
        self.wait()

    def start(self, data: Any, directory: Path, renderer: Any = None) -> None:
        """Hand the worker its job, ``renderer`` (default :func:`render`) of ``data``,
        and return at once (:meth:`wait` for it); without a worker, :meth:`wait` renders
        it here.
        """
        self._job = (renderer or render, data, Path(directory))
        if self._proc is None:
            return
        try:
            self._conn.send(self._job)
        except OSError:  # it died before it was given the job: wait() says so
            pass

    def wait(self) -> None:
        """Wait for the job given by :meth:`start` (or render it here); raise its error."""
        job, self._job = self._job, None
        if job is None:
            raise RuntimeError("plot worker: wait() without start()")
        if self._proc is None:
            job[0](job[1], job[2])
            return
        try:
            err = self._conn.recv()
        except (OSError, EOFError) as exc:  # it died (killed, out of memory) before replying
            self._proc.join(timeout=5)
            code, self._proc = self._proc.exitcode, None
            raise RuntimeError(
                f"plot worker died before drawing the figures (exit code {code})"
            ) from exc
        self._proc.join()
        self._proc = None
        if err is not None:
            raise RuntimeError(f"plot worker failed: {err}")

    def abandon(self) -> None:
        """Stop the worker in the middle of its job (the folder it draws into is going away)."""
        self._job = None
        if self._proc is not None:
            self._proc.terminate()
            self._proc.join(timeout=5)
            self._proc = None

    def close(self) -> None:
        """Stop the worker if it was never given a job."""
        if self._proc is not None:
            try:
                self._conn.send(None)
            except OSError:  # it is gone already
                pass
            self._proc.join(timeout=5)
            self._proc = None
