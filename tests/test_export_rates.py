"""The sampling rate of what is written: ``trajectory.csv`` of a solve and of an export,
and ``joint_trajectory.json``. A solve's ``trajectory.csv`` (and an export with
``exact_end_rate``) splits Tt into a whole number of equal steps, the number nearest
Tt x rate (so within half a step of the request); an export by default keeps the
requested period exactly and ends with one shorter step at Tt, as a controller expects.
Either way the last sample is Tt exactly, and every rate the files state (``rate_hz`` of
the JSON and of ``export.json``, the summary's line) is the one of the samples written,
computed here from the written times.

The rates asked for put Tt x rate half-way between whole numbers on either side
(fractions 0.2 and 0.8), where rounding down, rounding up and the request itself differ.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from capaman_nlp import load_problem, load_solution, save_solution, solve
from capaman_nlp.reports.export import export_result


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    sol = solve(load_problem("capaman_prototype"), "complete", start="initial")
    assert sol.ok
    return sol, tmp_path_factory.mktemp("rates")


def rate_for(Tt: float, near: float, fraction: float) -> float:
    """A rate [Hz] near ``near`` with Tt x rate = a whole number + ``fraction``."""
    return (np.floor(Tt * near) + fraction) / Tt


def csv_times(path, skip: int) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=skip, ndmin=2)[:, 0]


def check_grid(t: np.ndarray, Tt: float, rate: float) -> float:
    """Assert the written times are the uniform grid of Tt nearest ``rate``; return the
    rate of the samples written [Hz].
    """
    steps = len(t) - 1
    assert t[0] == 0.0 and t[-1] == Tt  # the last sample is Tt itself
    assert steps == round(Tt * rate) and abs(steps - Tt * rate) <= 0.5  # half a step of the request
    np.testing.assert_allclose(np.diff(t), Tt / steps, rtol=1e-9)
    return steps / (t[-1] - t[0])


@pytest.mark.parametrize(
    "near, fraction", [(500.0, 0.8), (500.0, 0.2), (90.0, 0.8), (1000.0, 0.5001)]
)
def test_a_solves_trajectory_csv_is_within_half_a_step_of_the_rate(plan, near, fraction):
    sol, tmp = plan
    rate = rate_for(sol.travel_time, near, fraction)
    out = save_solution(sol, tmp / f"run-{near:g}-{fraction:g}", plots=False, rate=rate)
    t = csv_times(out / "trajectory.csv", 1)
    written = check_grid(t, sol.travel_time, rate)
    line = [
        ln
        for ln in (out / "summary.md").read_text().splitlines()
        if ln.startswith("trajectory.csv:")
    ]
    assert line == [
        f"trajectory.csv: {written:.6g} Hz ({len(t) - 1} equal steps of {1e3 / written:.6g} ms, "
        f"the last row at Tt = {sol.travel_time:.6g} s)."
    ]


@pytest.fixture(scope="module")
def saved(plan):
    sol, tmp = plan
    return sol, save_solution(sol, tmp / "saved", plots=False)


def check_period(t: np.ndarray, Tt: float, rate: float) -> float:
    """Assert the written times keep the period 1/rate and end with one shorter step at
    Tt; return the last step [s].
    """
    assert t[0] == 0.0 and t[-1] == Tt
    np.testing.assert_allclose(np.diff(t)[:-1], 1.0 / rate, rtol=1e-9)
    last = t[-1] - t[-2]
    assert 0.0 < last <= 1.0 / rate * (1 + 1e-9)
    assert len(t) - 1 == int(np.ceil(Tt * rate - 1e-9))
    return last


@pytest.mark.parametrize("near, fraction", [(200.0, 0.8), (200.0, 0.2)])
def test_an_exported_csv_keeps_the_requested_period(saved, tmp_path, near, fraction):
    sol, run = saved
    rate = rate_for(sol.travel_time, near, fraction)
    out = export_result(run, "csv", rate, tmp_path / "exp")
    t = csv_times(out / "trajectory.csv", 2)  # the status line, then the header
    last = check_period(t, load_solution(run).travel_time, rate)
    meta = json.loads((out / "export.json").read_text())
    assert meta["format"] == "csv" and meta["rate_hz"] == rate
    assert meta["timing"]["period_s"] == pytest.approx(1.0 / rate, rel=1e-15)
    assert meta["timing"]["last_step_s"] == pytest.approx(last, rel=1e-12)
    assert last == pytest.approx(fraction / rate, rel=1e-6)


@pytest.mark.parametrize("near, fraction", [(200.0, 0.8), (200.0, 0.2)])
def test_an_exported_csv_with_exact_end_rate_states_the_written_rate(
    saved, tmp_path, near, fraction
):
    sol, run = saved
    rate = rate_for(sol.travel_time, near, fraction)
    out = export_result(run, "csv", rate, tmp_path / "exp", exact_end_rate=True)
    t = csv_times(out / "trajectory.csv", 2)
    written = check_grid(t, load_solution(run).travel_time, rate)
    meta = json.loads((out / "export.json").read_text())
    assert meta["rate_hz"] == pytest.approx(written, rel=1e-12)
    assert meta["rate_hz"] != pytest.approx(rate, rel=1e-6)  # not the request


@pytest.mark.parametrize("near, fraction", [(100.0, 0.8), (100.0, 0.2), (1000.0, 0.8)])
def test_a_joint_trajectory_keeps_the_period_and_its_times(saved, tmp_path, near, fraction):
    sol, run = saved
    Tt = load_solution(run).travel_time
    rate = rate_for(Tt, near, fraction)
    out = export_result(run, "joint-trajectory", rate, tmp_path / "exp")
    data = json.loads((out / "joint_trajectory.json").read_text())
    ns = np.array(
        [
            p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"]
            for p in data["points"]
        ]
    )
    assert all(0 <= p["time_from_start"]["nanosec"] < 10**9 for p in data["points"])
    grid = np.append(np.arange(len(ns) - 1) / rate, Tt)
    # whole nanoseconds, rounded to the nearest: at most half a nanosecond off
    assert np.abs(ns - grid * 1e9).max() <= 0.5 + 1e-6
    check_period(grid, Tt, rate)
    meta = json.loads((out / "export.json").read_text())
    assert data["rate_hz"] == rate and meta["rate_hz"] == data["rate_hz"]


def test_a_rate_below_one_sample_per_plan_still_writes_both_ends(saved, tmp_path):
    """1 Hz on a 0.3 s plan: one step, t = 0 and Tt, its last step Tt."""
    sol, run = saved
    Tt = load_solution(run).travel_time
    assert Tt * 1.0 < 0.5
    out = export_result(run, "csv", 1.0, tmp_path / "exp")
    t = csv_times(out / "trajectory.csv", 2)
    assert t.tolist() == [0.0, Tt]
    meta = json.loads((out / "export.json").read_text())
    assert meta["rate_hz"] == 1.0 and meta["timing"]["last_step_s"] == pytest.approx(Tt, rel=1e-12)
    out = export_result(run, "csv", 1.0, tmp_path / "exact", exact_end_rate=True)
    assert json.loads((out / "export.json").read_text())["rate_hz"] == pytest.approx(
        1.0 / Tt, rel=1e-12
    )


def test_a_task_export_samples_its_arrivals_and_dwell_ends(tmp_path):
    sol = solve(load_problem("pick_and_place"), "complete", start="initial")
    run = save_solution(sol, tmp_path / "task", plots=False)
    out = export_result(run, "csv", 100.0, tmp_path / "exp")
    t = csv_times(out / "trajectory.csv", 2)
    events = json.loads((out / "export.json").read_text())["timing"]["events_s"]
    path = load_solution(run).path
    expected = sorted({*path.arrivals.tolist(), *path.starts.tolist()} - {0.0})
    assert events == pytest.approx(expected, abs=1e-12) and len(events) >= 3
    for e in events:
        assert np.min(np.abs(t - e)) <= 1e-12  # the event itself is a sample
    assert np.all(np.diff(t) > 1e-9)


def test_the_spline_export_loads_as_scipy_bsplines_and_is_the_plan(tmp_path):
    from scipy.interpolate import BSpline

    sol = solve(load_problem("pick_and_place"), "complete", start="initial")
    run = save_solution(sol, tmp_path / "task", plots=False)
    out = export_result(run, "joint-trajectory", 100.0, tmp_path / "exp")
    data = json.loads((out / "spline.json").read_text())
    assert (
        data["degree"] == 3 and data["order"] == 4 and len(data["segments"]) == sol.problem.segments
    )
    for seg in data["segments"]:
        b = BSpline(seg["knots_s"], seg["control_points_rad"], data["degree"])
        t = np.linspace(seg["t_start_s"], seg["t_start_s"] + seg["duration_s"], 57)
        S = sol.sample(t)
        np.testing.assert_allclose(b(t).T, S.alpha, atol=1e-12)
        np.testing.assert_allclose(b.derivative()(t).T, S.dalpha, rtol=1e-9, atol=1e-9)
