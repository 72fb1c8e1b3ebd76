"""The figures of a solve, a study and a sensitivity, read from the matplotlib Figure
objects the renderers build (axes, labels, lines, legends) and from the files they write:
150 dpi, every axis with a unit, the limits drawn where the problem has them, legends
outside the axes, one param figure per swept key, the infeasible points counted; the same
files whether drawn ahead and overlapped with the rest (the figures' process) or not.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import PROBLEMS
from PIL import Image

from capaman_nlp import load_problem, save_solution, solve
from capaman_nlp.reports import figures as figures_module
from capaman_nlp.reports.figures import figure_data, figures
from capaman_nlp.reports.plot_worker import PlotWorker, discard_prepared, prepare, render
from capaman_nlp.reports.sensitivity_files import sensitivity_figure
from capaman_nlp.reports.study_files import pareto_figure, render_study

UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module")
def min_time():
    """A minimum-time plan (GA start, IPOPT's NLP: ga_history.png too), its limits reached."""
    return figure_data(solve(load_problem(PROBLEMS / "min_time.yaml"), transcription="kinematic"))


@pytest.fixture(scope="module")
def motors():
    return figure_data(
        solve(load_problem(PROBLEMS / "capaman_prototype_motors.yaml"), start="initial")
    )


@pytest.fixture(scope="module")
def task_plan():
    return solve(load_problem(PROBLEMS / "pick_and_place.yaml"), start="initial")


@pytest.fixture(scope="module")
def task(task_plan):
    return figure_data(task_plan)


def _plot_axes(fig):
    """The axes of ``fig`` but colorbars."""
    return [ax for ax in fig.axes if not hasattr(ax, "_colorbar")]


def _assert_units(fig, name):
    for ax in _plot_axes(fig):
        assert UNIT.search(ax.get_ylabel()), f"{name}: y label {ax.get_ylabel()!r} has no unit"
        siblings = ax.get_shared_x_axes().get_siblings(ax)
        assert any(UNIT.search(a.get_xlabel()) for a in siblings), f"{name}: x axis without a unit"
        if hasattr(ax, "get_zlabel"):
            assert UNIT.search(ax.get_zlabel()), f"{name}: z label without a unit"


def _assert_legends_outside(fig, name):
    assert not any(ax.get_legend() for ax in fig.axes), f"{name}: a legend inside the axes"
    assert fig.legends, f"{name}: no legend"


def _hlines(ax):
    """The y values of the horizontal lines (axhline) of ``ax``."""
    out = []
    for ln in ax.get_lines():
        y = np.asarray(ln.get_ydata(), dtype=float)
        x = np.asarray(ln.get_xdata(), dtype=float)
        if len(y) == 2 and y[0] == y[1] and list(x) == [0, 1]:
            out.append(float(y[0]))
    return out


@pytest.mark.slow
def test_files_at_150_dpi(min_time, tmp_path):
    files = render(min_time, tmp_path)
    assert {p.name for p in files} >= {
        "torques.png",
        "path.png",
        "angles.png",
        "jerk.png",
        "motion.png",
        "ga_history.png",
    }
    for p in files:
        dpi = Image.open(p).info["dpi"]
        assert round(dpi[0]) == 150 and round(dpi[1]) == 150, (p.name, dpi)


@pytest.mark.parametrize("which", ["min_time", "motors", "task"])
def test_every_axis_has_a_unit_and_legends_sit_outside(which, request):
    data = request.getfixturevalue(which)
    for name, fig in figures(data).items():
        _assert_units(fig, name)
        _assert_legends_outside(fig, name)


def test_motion_shows_v_and_a_per_leg_with_the_limits_reached(min_time):
    fig = figures(min_time)["motion.png"]
    axes = np.array(_plot_axes(fig)).reshape(3, 2)
    for i in range(3):
        for j, what in enumerate(("velocity", "acceleration")):
            ax = axes[i, j]
            assert ("rad/s]" if j == 0 else "rad/s^2]") in ax.get_ylabel()
            lim = min_time[f"{what}_limits"][i]
            assert sorted(_hlines(ax)) == pytest.approx([-lim, lim])
    # time-optimal: legs 1 and 2 ride the velocity limit
    v, lim = np.abs(min_time["optimal"]["dalpha"]), min_time["velocity_limits"]
    assert (v.max(axis=1) >= 0.98 * lim).sum() >= 1
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert any("velocity limit" in t for t in labels) and any(
        "acceleration limit" in t for t in labels
    )


def test_torque_and_jerk_limits_drawn_per_leg_and_side(min_time):
    figs = figures(min_time)
    for i, ax in enumerate(_plot_axes(figs["torques.png"])):
        assert sorted(_hlines(ax)) == pytest.approx(sorted(min_time["torque_limits"][i]))
    for i, ax in enumerate(_plot_axes(figs["jerk.png"])):
        lim = min_time["jerk_limits"][i]
        assert {-lim, lim} <= set(_hlines(ax))


def test_infinite_limits_are_not_drawn(motors):
    data = {**motors, "torque_limits": np.tile([-np.inf, np.inf], (3, 1))}
    for ax in _plot_axes(figures(data)["torques.png"]):
        assert _hlines(ax) == []


def test_motor_limits_and_the_initial_trajectory(motors):
    fig = figures(motors)["motors.png"]
    axes = np.array(_plot_axes(fig)).reshape(3, 2)
    for i in range(3):
        for j, key in enumerate(("current", "voltage")):
            v = motors["motor_limits"][key][i]
            if np.isfinite(v):
                assert sorted(_hlines(axes[i, j])) == pytest.approx([-v, v])
            assert any(ln.get_label() == "initial" for ln in axes[i, j].get_lines())
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "initial" in labels


@pytest.mark.slow
def test_task_marks_one_style_apart_from_the_initial_trajectory(task):
    assert task["marks"] and task["dwells"]
    for name in ("torques.png", "angles.png", "jerk.png", "motion.png"):
        fig = figures(task)[name]
        for ax in _plot_axes(fig):
            marks = [ln for ln in ax.get_lines() if ln.get_label() == "waypoint / segment boundary"]
            initial = [ln for ln in ax.get_lines() if ln.get_label().endswith("initial")]
            assert marks, name
            assert {ln.get_linestyle() for ln in marks}.isdisjoint(
                {ln.get_linestyle() for ln in initial}
            )
            assert any(p.get_label() == "dwell" for p in ax.patches), name


def test_ga_history_on_a_log_axis(min_time):
    assert min_time["ga_history"]
    ax = figures(min_time)["ga_history.png"].axes[0]
    assert ax.get_yscale() == "log"


def _same_files(a, b):
    names = sorted(p.name for p in a.glob("*.png"))
    assert names and names == sorted(p.name for p in b.glob("*.png"))
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), f"{name} differs"


@pytest.mark.slow
@pytest.mark.parametrize("which", ["min_time", "motors", "task"])
def test_figures_made_ahead_and_drawn_in_two_processes_are_the_same_files(which, request, tmp_path):
    """What the figures' process does: the empty figures (axes and ticks) made ahead while
    the solve runs, then two shares drawn by two processes; the bytes of every figure drawn
    fresh here, one after another.
    """
    data = request.getfixturevalue(which)
    (tmp_path / "here").mkdir()
    (tmp_path / "ahead").mkdir()
    render(data, tmp_path / "here")
    try:
        made = prepare()
        render(data, tmp_path / "ahead", processes=2)
        left = sum(len(v) for v in figures_module._prepared.values())
    finally:
        discard_prepared()
    assert left < made  # this process drew from prepared figures
    _same_files(tmp_path / "here", tmp_path / "ahead")


@pytest.mark.slow
def test_a_solution_saved_with_its_figures_overlapped_is_the_same_files(task_plan, tmp_path):
    """save_solution with a PlotWorker (figures drawn in its process while the other files
    are written) against without (drawn here, after them): the same files, byte for byte.
    """
    save_solution(task_plan, tmp_path / "here")
    worker = PlotWorker()
    try:
        save_solution(task_plan, tmp_path / "overlapped", worker=worker)
    finally:
        worker.close()
    _same_files(tmp_path / "here", tmp_path / "overlapped")
    for name in ("solution.json", "trajectory.csv", "summary.md"):
        assert (tmp_path / "here" / name).read_bytes() == (
            tmp_path / "overlapped" / name
        ).read_bytes()


def test_a_failed_write_gives_up_the_figures_process(task_plan, tmp_path, monkeypatch):
    """The other files fail while the figures are drawn: the error is the caller's, the
    worker is stopped, and no folder is left half written.
    """
    import capaman_nlp.reports.solution_files as files

    def broken(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(files, "trajectory_csv", broken)
    worker = PlotWorker()
    with pytest.raises(OSError, match="disk full"):
        save_solution(task_plan, tmp_path / "o", worker=worker)
    assert worker._proc is None and not (tmp_path / "o").exists()
    worker.close()


def _rows():
    rows = []
    for k in range(6):
        rows.append(
            {
                "index": k,
                "ok": True,
                "pareto": k % 2 == 0,
                "f": 0.5 + 0.01 * k,
                "E": 1.0 + k,
                "Tt": 0.4 + 0.01 * k,
                "J": 100.0 + 10 * k,
                "point": {
                    "objective.energy": "absolute" if k < 3 else "electrical",
                    "trajectory.start_deg": [70.0 + k, 60.0, 85.0],
                    "masses.payload": 0.1 * k,
                },
            }
        )
    return rows


@pytest.mark.slow
def test_study_figures(tmp_path):
    data = {
        "study": {"name": "s", "model": "complete", "energy": "absolute"},
        "rows": _rows(),
        "infeasible": 2,
    }
    names = {p.name for p in render_study(data, tmp_path)}
    assert names == {
        "pareto.png",
        "param_objective.energy.png",
        "param_trajectory.start_deg.png",
        "param_masses.payload.png",
    }  # one per key, not per component
    for name in names:
        assert round(Image.open(tmp_path / name).info["dpi"][0]) == 150
    fig = pareto_figure(data)
    assert "2 infeasible" in fig._suptitle.get_text()
    panels = _plot_axes(fig)
    assert len(panels) == 2  # two energy definitions, two panels
    assert {"absolute" in panels[0].get_ylabel(), "electrical" in panels[1].get_ylabel()} == {True}
    assert any(t.get_text() == "#0" for t in panels[0].texts)  # points labelled
    _assert_units(fig, "pareto.png")


def test_sensitivity_figure():
    sens = [
        SimpleNamespace(key=k, value=1.0, df_dp=d, elasticity=e)
        for k, d, e in (
            ("masses.platform", 0.1, 0.1),
            ("geometry.b", -0.2, -0.2),
            ("gravity", 0.0, 0.0),
            ("objective.weights.0", 0.3, 0.3),
            ("limits.time.1", 1e-14, 1e-14),
        )
    ]
    sol = SimpleNamespace(
        optimal=SimpleNamespace(f=1.0), problem=SimpleNamespace(name="p"), model="complete"
    )
    fig = sensitivity_figure(sol, sens)  # type: ignore[arg-type]
    axes = fig.axes
    assert all(UNIT.search(ax.get_xlabel()) for ax in axes)  # every panel
    bars = [t.get_text() for ax in axes for t in ax.get_yticklabels()]
    assert "gravity" not in bars and "limits.time.1" not in bars  # zero bars dropped
    assert fig.legends and len(fig.legends[0].get_texts()) >= 2
