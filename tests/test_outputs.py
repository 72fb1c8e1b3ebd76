"""Outputs people use: sampling a plan, the CSV grid, export, installed problems, --help."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
from helpers import ROOT, cli

from capaman_nlp import load_problem, load_solution, save_solution, solve
from capaman_nlp.reports.export import export_times, joint_trajectory


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    sol = solve(load_problem("capaman_prototype"), "complete", start="initial")
    out = tmp_path_factory.mktemp("out") / "run"
    save_solution(sol, out, plots=False, rate=500.0)
    return sol, out


def _csv(path):
    head = path.read_text().splitlines()[0].split(",")
    return {h.split(" [")[0]: k for k, h in enumerate(head)}, np.loadtxt(
        path, delimiter=",", skiprows=1
    )


def test_the_csv_grid_is_uniform_and_ends_at_tt(saved):
    sol, out = saved
    col, data = _csv(out / "trajectory.csv")
    t = data[:, col["t"]]
    assert t[0] == 0.0 and t[-1] == sol.travel_time
    np.testing.assert_allclose(np.diff(t), np.diff(t)[0], rtol=1e-8)
    assert abs(1.0 / np.diff(t)[0] - 500.0) < 500.0 / (
        sol.travel_time * 500.0
    )  # rounded to whole steps


def test_sample_at_the_csv_times_equals_the_csv(saved):
    sol, out = saved
    col, data = _csv(out / "trajectory.csv")
    S = load_solution(out).sample(data[:, col["t"]])
    for name, arr in (("alpha", S.alpha), ("dalpha", S.dalpha), ("tau", S.tau), ("power", S.power)):
        saved_cols = data[:, [col[f"{name}_{i}"] for i in (1, 2, 3)]].T
        np.testing.assert_allclose(
            arr, saved_cols, rtol=1e-8, atol=1e-9 * max(1.0, np.abs(saved_cols).max())
        )


def test_joint_trajectory_export_reads_back_as_the_plan(saved):
    sol, out = saved
    r = cli("export", str(out), "--rate", "200", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    data = json.loads((out / "export-joint-trajectory" / "joint_trajectory.json").read_text())
    assert data["joint_names"] == ["crank_1", "crank_2", "crank_3"]
    t = np.array(
        [
            p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"]
            for p in data["points"]
        ]
    )
    assert t[-1] == pytest.approx(sol.travel_time, abs=1e-9)
    S = sol.sample(t)
    for key, arr in (
        ("positions", S.alpha),
        ("velocities", S.dalpha),
        ("accelerations", S.ddalpha),
        ("effort", S.tau),
    ):
        # time_from_start carries whole nanoseconds: compare at that resolution
        np.testing.assert_allclose(
            np.array([p[key] for p in data["points"]]).T, arr, rtol=1e-7, atol=1e-6
        )
    t, timing = export_times(sol, 200.0)
    assert joint_trajectory(sol, t, timing)["rate_hz"] == data["rate_hz"] == 200.0


def test_an_installed_problem_solves_from_any_directory(tmp_path):
    r = cli(
        "solve",
        "--problem",
        "capaman_prototype",
        "--start",
        "initial",
        "--no-plots",
        "--quiet",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "results" / "capaman_prototype-complete" / "solution.json").is_file()
    r = cli("inspect", cwd=tmp_path)
    assert r.returncode == 0 and "installed problems" in r.stdout and "min_time" in r.stdout


def test_every_option_of_every_command_has_help_text():
    from capaman_nlp.cli_args import build_parser

    ap = build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) >= {
        "inspect",
        "solve",
        "sweep",
        "sensitivity",
        "paper",
        "replay",
        "export",
    }
    for name, p in sub.choices.items():
        text = p.format_help()
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"{name} {action.option_strings or action.dest} has no help text"
            for opt in action.option_strings:
                assert opt in text
            takes_value = (
                action.nargs != 0
                and action.option_strings
                and action.default not in (None, [], False)
            )
            if takes_value:
                assert "default" in action.help, (
                    f"{name} {action.option_strings} does not say its default"
                )


@pytest.mark.slow
def test_the_motion_gif_has_the_expected_frames(saved, tmp_path):
    from PIL import Image, ImageSequence

    from capaman_nlp.reports.animation import animate, mechanism_points

    sol, _ = saved
    path = animate(sol, tmp_path / "m.gif", frames=12)
    frames = sum(1 for _ in ImageSequence.Iterator(Image.open(path)))
    assert frames == 12 and path.stat().st_size < 400_000
    # by default the whole of the longer motion, played at the stated slow motion
    from capaman_nlp.reports.animation import FPS, slow_motion

    T = max(sol.problem.initial_path.total, sol.travel_time)
    gif = Image.open(animate(sol, tmp_path / "d.gif"))
    playback = gif.n_frames * gif.info["duration"] / 1000
    assert gif.info["duration"] == round(1000 / FPS)
    assert playback == pytest.approx(slow_motion(T) * T, abs=2 / FPS)
    pts = mechanism_points(sol.problem, sol.problem.start_rad)  # the drawing closes the loops
    np.testing.assert_allclose(
        np.linalg.norm(pts["At"] - pts["Dt"], axis=1), sol.problem.geometry.a, rtol=1e-12
    )
    np.testing.assert_allclose(
        np.linalg.norm(pts["H"] - pts["foot"], axis=1), sol.problem.geometry.h, rtol=1e-9
    )


@pytest.mark.slow
def test_sweep_progress_advances_once_per_point(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text(
        "name: s\nproblem: capaman_prototype\nmodel: simplified\nblock: 3\n"
        "vary:\n  masses.payload: [0.0, 0.5, 1.0]\n"
    )
    r = cli("sweep", str(study), "--out", str(tmp_path / "o"), "--progress", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("sweep s")]
    assert [ln.split("|")[-1].split()[0] for ln in lines] == ["1/3", "2/3", "3/3"]
    assert "3 optimal" in r.stdout


@pytest.mark.slow
def test_sweep_rows_give_the_table_csv_columns(tmp_path):
    import csv

    from capaman_nlp import sweep

    study = {
        "problem": load_problem("capaman_prototype"),
        "model": "simplified",
        "vary": {"masses.payload": [0.0, 0.5]},
    }
    rows = sweep(study, out=tmp_path / "o")
    with open(tmp_path / "o" / "table.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [list(r.to_row()) for r in rows] == [list(t) for t in table]
    assert rows[1].to_row()["masses.payload"] == 0.5 and float(table[1]["E [J]"]) == pytest.approx(
        rows[1]["E"]
    )


def test_solution_json_times_every_stage(tmp_path):
    sol = solve(load_problem("capaman_prototype"), "complete", rng_seed=1)
    t = sol.solver.timings
    assert set(t) == {"build", "ga", "ipopt", "verification"} and min(t.values()) > 0
    assert t["ipopt"] + t["verification"] <= sol.solver.solve_time_s * 1.01 + 1e-3
    save_solution(sol, tmp_path / "run", plots=False)
    assert set(
        json.loads((tmp_path / "run" / "solution.json").read_text())["solver"]["timings"]
    ) == set(t)
    assert load_solution(tmp_path / "run").solver.timings == pytest.approx(t)


def test_quiet_prints_nothing_on_success(tmp_path):
    import os

    env = dict(os.environ, CAPAMAN_NLP_COMPILE="0")  # no cache notice either
    r = cli(
        "solve",
        "--no-plots",
        "--quiet",
        "--ga-generations",
        "5",
        "--out",
        str(tmp_path / "o"),
        cwd=tmp_path,
        env=env,
    )
    assert (
        r.returncode == 0 and r.stdout == "" and r.stderr == ""
    )  # the GA once left a stray newline
