"""A run-in and run-out from rest for a cycle that flies through its start
(``trajectory.run_in``, ``trajectory.periods``), planned with the periodic cycle in one NLP.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
import yaml

from capaman_nlp.cli import main
from capaman_nlp.exceptions import ProblemError
from capaman_nlp.planning.planner import Planner
from capaman_nlp.problem import load_problem
from capaman_nlp.reports.export import export_result
from capaman_nlp.reports.solution_files import save_solution
from capaman_nlp.transcription.segments import SegmentLayout

#: f of pick_and_place flying through its start (simplified model, exact Hessian), on main
#: before the run-in (38ceb8f^). The exact Hessian, because the limited-memory IPOPT's path
#: (and the local optimum it ends at, 5e-5 apart here) follows its update, not the NLP.
FLY_F = 0.6102451037577984


@pytest.fixture(scope="module")
def flying():
    return load_problem("pick_and_place").replace({"trajectory.rest_at_start": False})


@pytest.fixture(scope="module")
def run_in(flying):
    p = flying.replace({"trajectory.run_in": True, "trajectory.periods": 2})
    return p, Planner(p, "simplified").solve(p)


def _joins(path):
    """(left, right) states [alpha, v, a] at every inner point of a plan."""
    return [(path.ends(k)[1], path.ends(k + 1)[0]) for k in range(len(path.times) - 1)]


@pytest.mark.slow
def test_the_executed_motion_starts_and_ends_at_rest_and_is_c2(run_in):
    p, s = run_in
    assert s.ok, s.verification.violated
    assert p.segments == 6 and [pt.rest for pt in p.task_points] == [
        True,
        False,
        True,
        False,
        False,
        True,
        True,
    ]
    S = s.sample()  # the 1 kHz grid
    for q in (S.dalpha, S.ddalpha):
        assert np.abs(q[:, [0, -1]]).max() < 1e-9
    for pt, (left, right) in zip(p.task_points[1:-1], _joins(s.path)):
        for d in range(3):
            assert np.abs(left[d] - right[d]).max() < 1e-9 * max(1.0, float(np.abs(left[d]).max()))
        if not pt.rest:
            assert np.abs(left[1]).max() > 1e-3  # flown through, not stopped
    assert s.verification.task["cycle_wrap"] < 1e-9


@pytest.mark.slow
def test_the_periodic_part_is_one_cycle(run_in):
    """The run-in ends in the junction state period 2 passes w_0 with; the segment that
    repeats (w_0 to the place stop) is the same spline; one period ends where it starts.
    """
    p, s = run_in
    path = s.path
    at_w0 = [path.ends(0)[1], path.ends(3)[1]]  # the run-in's end, period 2's w_0
    for d in range(3):
        assert np.abs(at_w0[0][d] - at_w0[1][d]).max() < 1e-9 * max(
            1.0, float(np.abs(at_w0[0][d]).max())
        )
    assert np.abs(path.control_points[4] - path.control_points[1]).max() < 1e-12
    assert path.times[4] == pytest.approx(path.times[1], abs=1e-12)
    start, end = path.ends(1)[0], path.ends(3)[1]  # one period, w_0 to w_0
    for d in range(3):
        assert np.abs(start[d] - end[d]).max() < 1e-9
    assert SegmentLayout.of(8, [pt.rest for pt in p.task_points], 3, True, 2).repeats == ((4, 1),)


@pytest.mark.slow
def test_a_cycle_without_run_in_is_unchanged(flying):
    seg = SegmentLayout.of(8, [pt.rest for pt in flying.task_points], 3, True)
    assert seg.junction == (0, 1, -1, 0) and seg.repeats == ()
    s = Planner(flying, "simplified", hessian="exact").solve(flying)
    assert s.optimal.f == pytest.approx(FLY_F, rel=1e-8)


@pytest.mark.slow
def test_every_limit_holds_on_the_run_in_and_out(flying, run_in):
    _, free = run_in
    S = free.sample()
    v_in = float(np.abs(S.dalpha[:, S.t <= free.path.arrivals[1]]).max())
    cap = round(0.8 * v_in, 3)
    p = flying.replace({"trajectory.run_in": True, "trajectory.periods": 2, "limits.velocity": cap})
    s = Planner(p, "simplified").solve(p)
    assert s.ok, s.verification.violated
    S = s.sample()
    ends = (S.t <= s.path.arrivals[1]) | (S.t >= s.path.arrivals[-2])
    assert float(np.abs(S.dalpha[:, ends]).max()) <= cap * (1 + 1e-6)
    assert float(np.abs(S.dalpha[:, ends]).max()) >= cap * (1 - 1e-3)  # it binds there
    assert np.abs(S.tau).max() <= 5.0


def test_one_period_and_three(flying):
    for K, S in ((1, 3), (3, 9)):
        p = flying.replace({"trajectory.run_in": True, "trajectory.periods": K})
        assert p.segments == S
    three = flying.replace({"trajectory.run_in": True, "trajectory.periods": 3})
    assert three.task_points[4].window == (-np.inf, np.inf) and three.task_points[2].window == (
        0.0,
        0.5,
    )
    assert SegmentLayout.of(8, [pt.rest for pt in three.task_points], 3, True, 3).repeats == (
        (4, 1),
        (5, 2),
        (6, 3),
        (7, 1),
    )


@pytest.mark.parametrize(
    "changes, key",
    [
        ({"trajectory.run_in": True}, "trajectory.run_in"),  # the cycle rests at its start
        ({"trajectory.periods": 2, "trajectory.rest_at_start": False}, "trajectory.periods"),
        (
            {"trajectory.run_in": True, "trajectory.rest_at_start": False, "trajectory.periods": 0},
            "trajectory.periods",
        ),
        (
            {
                "trajectory.run_in": True,
                "trajectory.rest_at_start": False,
                "trajectory.periods": 2.5,
            },
            "trajectory.periods",
        ),
        (
            {
                "trajectory.run_in": True,
                "trajectory.rest_at_start": False,
                "trajectory.periods": 21,
            },
            "trajectory.periods",
        ),
        ({"trajectory.run_in": "yes", "trajectory.rest_at_start": False}, "trajectory.run_in"),
    ],
)
def test_bad_run_in_keys_exit_2(changes, key, tmp_path, capsys):
    d = load_problem("pick_and_place").to_dict()
    for k, v in changes.items():
        d["trajectory"][k.split(".")[1]] = v
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["solve", "--problem", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert key in capsys.readouterr().err
    with pytest.raises(ProblemError) as e:
        load_problem("pick_and_place").replace(changes)
    assert e.value.key == key


def test_an_open_task_has_no_run_in():
    with pytest.raises(ProblemError) as e:
        load_problem("capaman_prototype").replace({"trajectory.run_in": True})
    assert e.value.key == "trajectory.run_in"


@pytest.mark.slow
def test_saved_exported_and_summarised_from_rest(run_in, tmp_path):
    p, s = run_in
    out = save_solution(s, tmp_path / "r")
    summary = (out / "summary.md").read_text()
    assert (
        "Run-in plan: from rest at the start, 2 period(s)" in summary
        and "cycles per hour" not in summary
    )
    assert "trajectory.rest_at_start: true" not in summary
    exp = export_result(out, "csv", 100.0)
    rows = list(
        csv.DictReader(line for line in (exp / "trajectory.csv").open() if not line.startswith("#"))
    )
    rates = [k for k in rows[0] if k.startswith(("dalpha", "ddalpha"))]
    assert rates and all(abs(float(r[k])) < 1e-9 for r in (rows[0], rows[-1]) for k in rates)
    assert len(rates) == 6 and float(rows[-1]["t [s]"]) == pytest.approx(s.travel_time, abs=1e-9)
    again = p.to_dict()["trajectory"]
    assert again["run_in"] is True and again["periods"] == 2
