"""motion.gif: drawn where the 3-D axes puts the mechanism, the same bytes for the same plan
(alone, beside the figures, or exported from the saved result), every frame of the motion.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image, ImageSequence

from capaman_nlp import load_problem, save_solution, solve
from capaman_nlp.reports.animation import FPS, animate, project, render_frames, slow_motion
from capaman_nlp.reports.export import export_result


@pytest.fixture(scope="module")
def plan():
    sol = solve(load_problem("capaman_prototype"), "complete", start="initial")
    assert sol.ok
    return sol


def _frames(path):
    return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(Image.open(path))]


def test_project_puts_points_where_mplot3d_draws_them():
    """The frames' lines are drawn at project()'s pixels: the same as a Line3D of the
    drawn 3-D axes (perspective, unequal box aspect), to a millionth of a pixel.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pts = np.random.default_rng(0).uniform([-150, -120, 0], [100, 110, 190], (40, 3))
    fig = Figure(figsize=(5.6, 4.6), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.set(xlim=(-150, 100), ylim=(-120, 110), zlim=(0, 190))
    ax.set_box_aspect((250, 230, 190))
    (line,) = ax.plot(*pts.T)
    canvas.draw()
    drawn = ax.transData.transform(line.get_xydata())
    np.testing.assert_allclose(project(ax, pts), drawn, atol=1e-6)
    np.testing.assert_allclose(project(ax, pts.reshape(4, 10, 3)).reshape(-1, 2), drawn, atol=1e-6)


def test_the_gif_has_every_frame_at_the_stated_rate_and_the_same_bytes_each_time(plan, tmp_path):
    a, b = animate(plan, tmp_path / "a.gif"), animate(plan, tmp_path / "b.gif")
    assert a.read_bytes() == b.read_bytes()
    T = max(plan.problem.initial_path.total, plan.travel_time)
    slow = slow_motion(T)
    gif = Image.open(a)
    assert gif.n_frames == int(np.ceil(T * FPS * slow)) + 1  # the whole motion
    assert gif.info["duration"] == round(1000 / FPS) and gif.info["loop"] == 0
    # the GIF is the rendered frames in its palette: the same picture, frame by frame
    images, stated = render_frames(plan)
    assert stated == slow and len(images) == gif.n_frames
    for got, want in zip(_frames(a), images):
        far = np.abs(got.astype(int) - np.asarray(want, dtype=int)).max(axis=2) > 48
        assert far.mean() < 0.002
    # and the mechanism moves: the first and last frames differ where it is drawn
    assert (np.asarray(images[0]) != np.asarray(images[-1])).any(axis=2).sum() > 500


@pytest.mark.slow
def test_the_gif_is_the_same_file_drawn_beside_the_figures_alone_or_exported(plan, tmp_path):
    """A GIF drawn by ``solve --animate`` (the figures drawn in the figures' process
    meanwhile), by ``--no-plots --animate`` and by ``export --format gif`` of the saved
    result: one and the same file.
    """
    from capaman_nlp.reports.plot_worker import PlotWorker

    worker = PlotWorker()
    try:
        save_solution(plan, tmp_path / "overlapped", worker=worker, animate=True)
    finally:
        worker.close()
    save_solution(plan, tmp_path / "alone", plots=False, animate=True)
    exported = export_result(tmp_path / "alone", "gif", rate=1000.0, out=tmp_path / "e")
    gif = (tmp_path / "alone" / "motion.gif").read_bytes()
    assert (tmp_path / "overlapped" / "motion.gif").read_bytes() == gif
    assert (exported / "motion.gif").read_bytes() == gif
    assert any((tmp_path / "overlapped").glob("*.png"))
