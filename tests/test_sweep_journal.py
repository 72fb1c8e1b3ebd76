"""A sweep's output and journal under stress: a second sweep into the same folder, damaged
journal points, an interruption, and the cost of validating a large grid.
"""

from __future__ import annotations

import json

import pytest

import capaman_nlp.cli as cli
import capaman_nlp.studies.study as study_module
from capaman_nlp import load_problem, sweep
from capaman_nlp.exceptions import OutputError
from capaman_nlp.reports.output import output_lock
from capaman_nlp.studies import resolve_study, run_block
from capaman_nlp.studies.journal import JournalWarning

STUDY = {
    "name": "small",
    "model": "simplified",
    "vary": {"objective.weights": [[0.3, 0.3, 0.4], [0.5, 0.2, 0.3]]},
    "start": "initial",
    "block": 2,
}


@pytest.fixture(scope="module")
def study():
    return resolve_study(dict(STUDY, problem=load_problem("capaman_prototype")))


def test_a_second_sweep_into_a_locked_folder_is_refused(study, tmp_path):
    out = tmp_path / "run"
    with output_lock(out):
        with pytest.raises(OutputError) as err:
            sweep(study, out=out, plots=False)
    assert err.value.key == "--out" and "another run" in str(err.value)
    assert not (tmp_path / "run.partial").exists() and not out.exists()
    rows = sweep(study, out=out, plots=False)  # released: it runs
    assert len(rows) == 2 and not (tmp_path / ".run.lock").exists()


@pytest.mark.parametrize("damage", ["truncated", "missing_field", "other_point"])
def test_a_damaged_journal_point_is_solved_again_and_said(study, tmp_path, damage):
    work = tmp_path / "run.partial"
    (work / "points").mkdir(parents=True)
    (work / "study.json").write_text(json.dumps({"hash": study["hash"]}))
    first = run_block(study, [0, 1], str(work))
    path = work / "points" / "00001.json"
    row = json.loads(path.read_text())
    if damage == "truncated":
        path.write_text(path.read_text()[:40])
    elif damage == "missing_field":
        del row["control_points_rad"]
        path.write_text(json.dumps(row))
    else:
        row["point"] = {"objective.weights": [0.9, 0.0, 0.1]}
        path.write_text(json.dumps(row))
    with pytest.warns(JournalWarning, match="point 1"):
        rows = sweep(study, out=tmp_path / "run", plots=False)
    assert rows[0]["wall_s"] == first[0]["wall_s"]  # point 0 taken from the journal
    assert rows[1]["ok"] and rows[1]["f"] == pytest.approx(first[1]["f"], rel=1e-6)
    assert (
        "1 taken from the journal of an earlier run"
        in (tmp_path / "run" / "summary.md").read_text()
    )


def test_a_large_grid_checks_each_value_once(monkeypatch):
    calls = []
    real = study_module.point_problem
    monkeypatch.setattr(study_module, "point_problem", lambda *a: calls.append(1) or real(*a))
    data = dict(
        STUDY,
        problem=load_problem("capaman_prototype"),
        vary={
            "masses.payload": {"range": [0.0, 1.0, 40]},
            "limits.time.1": {"range": [0.4, 0.6, 40]},
        },
    )
    s = resolve_study(data)
    assert len(s["points"]) == 1600 and len(calls) == 80


def test_a_value_valid_only_beside_another_key_is_accepted():
    """limits.time.0 = 0.6 is refused alone (the base's upper bound is 0.5) but valid in
    its point, which raises the upper bound too.
    """
    data = dict(
        STUDY,
        problem=load_problem("capaman_prototype"),
        combine="zip",
        vary={"limits.time.0": [0.1, 0.6], "limits.time.1": [0.5, 0.9]},
    )
    assert len(resolve_study(data)["points"]) == 2
    data["vary"] = {"limits.time.0": [0.1, 0.6], "limits.time.1": [0.5, 0.55]}
    with pytest.raises(Exception, match="study point 1"):
        resolve_study(data)


def test_an_interrupted_sweep_says_what_it_kept(tmp_path, monkeypatch, capsys):
    study_file = tmp_path / "s.yaml"
    study_file.write_text(json.dumps(dict(STUDY, problem="capaman_prototype")))

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("capaman_nlp.studies.sweep", interrupted)
    code = cli.main(["sweep", str(study_file), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == cli.EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert (
        "out.partial" in err and "resumes" in err and "nothing was written" not in err.split(";")[0]
    )
