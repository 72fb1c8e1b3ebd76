"""A study that executes its plans (``execution.*`` keys, docs/studies.md#executing-the-plans):
points that differ only in execution keys share one solve, rows gain execution metrics with
units, bad execution settings exit 2 naming the key before any solve, the journal resumes
with them, MuJoCo missing is one error line, and the studies layer never imports sim.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import pytest
from helpers import PROTO, ROOT, cli, one_line_error, write_file

import capaman_nlp.studies.runner as runner
from capaman_nlp import ProblemError, sweep
from capaman_nlp.studies import resolve_study, run_block
from capaman_nlp.studies.executing import plan_groups, settings_of
from capaman_nlp.studies.journal import JournalWarning

#: Two plans (two time limits) x two bandwidths; the bandwidth axis first, so the points of
#: one plan are not neighbours in the grid. No settle window: the tests stay fast.
STUDY = {
    "name": "gains",
    "model": "simplified",
    "vary": {"execution.bandwidth": [5.0, 20.0], "limits.time.1": [0.4, 0.5]},
    "execution": {"settle": 0.0},
}


def study_of(proto, **over):
    return resolve_study({**STUDY, "problem": proto, **over})


def test_settings_merge_the_section_and_the_point(proto):
    """Unit: no simulation. execution.perturb.KEY and an execution.perturb mapping join the
    section's perturb; a plan's points are grouped in order of first appearance.
    """
    s = resolve_study(
        {
            **STUDY,
            "problem": proto,
            "execution": {"settle": 0.1, "perturb": {"masses.bar": "+10%"}},
            "vary": {
                "execution.perturb.masses.payload": [0.0, 0.5],
                "execution.perturb": [{"gravity": 9.7}],
                "execution.kp": [[1.0, 2.0, 3.0]],
                "limits.time.1": [0.4, 0.5],
            },
        }
    )
    assert settings_of(s, s["points"][1]) == {
        "settle": 0.1,
        "kp": [1.0, 2.0, 3.0],
        "perturb": {"masses.bar": "+10%", "masses.payload": 0.0, "gravity": 9.7},
    }
    assert plan_groups(s) == [[0, 2], [1, 3]]
    assert plan_groups(
        resolve_study(
            {**STUDY, "problem": proto, "execution": {}, "vary": {"limits.time.1": [0.4, 0.4]}}
        )
    ) == [[0], [1]]  # a study that does not execute solves every point, as sweeps always did


@pytest.fixture(scope="module")
def executed(proto, tmp_path_factory):
    """The study swept once, counting the solves."""
    from capaman_nlp.sim import StudyExecutor

    solves = []
    real = runner.Planner.solve
    mp = pytest.MonkeyPatch()
    mp.setattr(
        runner.Planner, "solve", lambda self, *a, **k: solves.append(1) or real(self, *a, **k)
    )
    out = tmp_path_factory.mktemp("study") / "gains"
    try:
        rows = sweep(study_of(proto), out=out, executor=StudyExecutor())
    finally:
        mp.undo()
    return rows, solves, out


@pytest.mark.slow
def test_points_that_differ_only_in_execution_keys_share_one_solve(executed):
    rows, solves, _ = executed
    assert len(rows) == 4 and len(solves) == 2  # 4 points, 2 plans
    assert [r["start"] for r in rows] == ["base", "neighbour", "plan of #0", "plan of #1"]
    for a, b in ((0, 2), (1, 3)):  # same plan, other gains
        assert (
            rows[a]["control_points_rad"] == rows[b]["control_points_rad"]
            and rows[a]["f"] == rows[b]["f"]
        )
        assert rows[a]["execution"] != rows[b]["execution"]


@pytest.mark.slow
def test_rows_gain_execution_metrics_with_units(executed):
    rows, _, out = executed
    with open(out / "table.csv") as fh:
        table = list(csv.DictReader(fh))
    for col in (
        "exec.alpha_max [deg]",
        "exec.platform_max [mm]",
        "exec.feedback_share [-]",
        "exec.E_mech [J]",
        "exec.peak_feedback [N m]",
        "exec.saturated [s]",
        "exec.kp.0 [N m/rad]",
        "exec.closure [m]",
    ):
        assert col in table[0], col
        assert all(math.isfinite(float(r[col])) for r in table), col
    ex = [r["execution"] for r in rows]
    # the simplified model's plan on the complete mechanism: the feedback supplies the legs' torques
    assert all(
        e["exec.alpha_max [deg]"] > 1e-3 and 0.01 < e["exec.feedback_share [-]"] < 1 for e in ex
    )
    assert (
        ex[2]["exec.alpha_max [deg]"] < ex[0]["exec.alpha_max [deg]"] / 4
    )  # 4x the bandwidth tracks closer
    assert ex[2]["exec.kp.0 [N m/rad]"] == pytest.approx(
        16 * ex[0]["exec.kp.0 [N m/rad]"]
    )  # Kp ~ f^2
    assert all(abs(e["exec.E_mech [J]"] / e["exec.E_mech_plan [J]"] - 1) < 1 for e in ex)
    summary = (out / "summary.md").read_text()
    assert "## Executions" in summary and "exec.alpha_max [deg]" in summary
    assert (out / "param_execution.bandwidth.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "change, key",
    [
        ({"vary": {"execution.kpp": [1.0]}}, "execution.kpp"),  # no such setting
        ({"vary": {"execution.bandwidth": [5.0, 0.0]}}, "execution.bandwidth"),  # a bad value
        (
            {"vary": {"execution.perturb.masses.payloadx": [0.5]}},
            "execution.perturb.masses.payloadx",
        ),
        (
            {"vary": {"execution.perturb.masses.payload": [-1.0]}},
            "execution.perturb.masses.payload",
        ),
        (
            {"vary": {"execution.perturb.limits.time.1": [0.3]}},
            "execution.perturb.limits.time.1",
        ),  # not the machine's
        ({"execution": {"control": "pid"}}, "execution.control"),
        ({"execution": {"perturb": 3}}, "execution.perturb"),
        ({"execution": {"cycles": 2}}, "execution.cycles"),  # a move is no cycle
        ({"execution": {"seed": -1}}, "execution.seed"),
    ],
)
def test_a_bad_execution_setting_exits_2_naming_it_before_any_solve(
    tmp_path, monkeypatch, change, key
):
    solves = []
    monkeypatch.setattr(runner.Planner, "solve", lambda *a, **k: solves.append(1))
    data = {"problem": PROTO, "model": "simplified", "vary": {"limits.time.1": [0.4]}, **change}
    path = write_file(tmp_path, "s.yaml", json.dumps(data))  # JSON is YAML
    r = cli("sweep", path, "--out", str(tmp_path / "o"), cwd=tmp_path)
    one_line_error(r, f"error: {key} = ")
    assert not solves and not (tmp_path / "o").exists() and not (tmp_path / "o.partial").exists()


def test_without_mujoco_one_error_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    path = write_file(tmp_path, "s.yaml", json.dumps({**STUDY, "problem": PROTO}))
    r = cli("sweep", path, "--out", str(tmp_path / "o"), cwd=tmp_path)
    one_line_error(r, "execution = 'mujoco'", "pip install -e '.[sim]'")
    assert not (tmp_path / "o").exists()


def test_a_study_that_executes_needs_an_executor(proto, tmp_path):
    with pytest.raises(ProblemError) as e:
        sweep(study_of(proto), out=tmp_path / "o")
    assert e.value.key == "study.execution" and "StudyExecutor" in e.value.reason
    with pytest.raises(ProblemError):
        run_block(study_of(proto), [0], str(tmp_path))


@pytest.mark.slow
def test_the_journal_resumes_with_the_executions(proto, tmp_path, monkeypatch):
    """A sweep killed after its first block (one plan, two executions) resumes: the second
    plan alone is solved and executed; a journaled point missing its execution runs again.
    """
    from capaman_nlp.sim import StudyExecutor
    from capaman_nlp.sim.study_execution import StudyExecutor as Cls

    study = study_of(proto, block=1)
    work = tmp_path / "run.partial"
    (work / "points").mkdir(parents=True)
    (work / "study.json").write_text(json.dumps({"hash": study["hash"]}))
    first = run_block(
        study, [0, 2], str(work), executor=StudyExecutor()
    )  # block 0: plan 0, both gains
    ran, real = [], Cls.run
    monkeypatch.setattr(
        Cls, "run", lambda self, sol, settings: ran.append(settings) or real(self, sol, settings)
    )
    rows = sweep(study, out=tmp_path / "run", plots=False, executor=StudyExecutor())
    assert [r["execution"] for r in rows[::2]] == [
        r["execution"] for r in first
    ]  # taken from the journal
    assert len(ran) == 2 and all(r["execution"]["exec.alpha_max [deg]"] > 0 for r in rows)
    # a finished run's point without its execution is not this study's row: run again, said
    path = tmp_path / "run" / "points" / "00001.json"
    row = json.loads(path.read_text())
    del row["execution"]
    path.write_text(json.dumps(row))
    with pytest.warns(JournalWarning, match="point 1"):
        again = sweep(study, out=tmp_path / "run", plots=False, executor=StudyExecutor())
    assert len(ran) == 3 and again[1]["execution"] == rows[1]["execution"]


def test_the_studies_layer_imports_no_simulation():
    code = (
        "import sys, capaman_nlp.studies, capaman_nlp.studies.executing, capaman_nlp.cli; "
        "assert not [m for m in sys.modules if m.startswith('capaman_nlp.sim')], 'sim imported'"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_the_example_study_runs(tmp_path):
    """problems/studies/execution_gains.yaml: six executions of one plan (about 12 s)."""
    r = cli(
        "sweep",
        str(ROOT / "problems" / "studies" / "execution_gains.yaml"),
        "--out",
        str(tmp_path / "eg"),
        "--no-plots",
    )
    assert r.returncode == 0, r.stderr
    assert "executed in MuJoCo: 6 points on 1 plan " in r.stdout
    rows = json.loads((tmp_path / "eg" / "table.json").read_text())
    by = {(r["execution.bandwidth"], r["execution.perturb.masses.payload"]): r for r in rows}
    for f in (5.0, 10.0, 20.0):  # the payload the plan did not know of costs tracking and feedback
        assert by[(f, 0.5)]["exec.alpha_max [deg]"] > by[(f, 0.0)]["exec.alpha_max [deg]"]
        assert by[(f, 0.5)]["exec.feedback_share [-]"] > by[(f, 0.0)]["exec.feedback_share [-]"]


@pytest.mark.slow
def test_two_workers_give_the_same_executions(proto, tmp_path):
    from capaman_nlp.sim import StudyExecutor

    a = sweep(study_of(proto, block=1), out=tmp_path / "a", plots=False, executor=StudyExecutor())
    b = sweep(
        study_of(proto, block=1),
        out=tmp_path / "b",
        plots=False,
        workers=2,
        executor=StudyExecutor(),
    )
    assert [r["execution"] for r in a] == [
        r["execution"] for r in b
    ]  # the executor pickles; one plan a block
    assert [r["start"] for r in b] == ["base", "base", "plan of #0", "plan of #1"]


def test_a_setting_refused_on_the_base_problem_is_checked_in_its_points(proto):
    """+20 % of the prototype's payload (0 kg) changes nothing: refused on the base problem,
    valid where the points set a payload, and refused naming the point that sets none.
    """
    from capaman_nlp.sim import StudyExecutor
    from capaman_nlp.studies.study import check_execution

    ok = study_of(
        proto, vary={"masses.payload": [0.5, 1.0], "execution.perturb.masses.payload": ["+20%"]}
    )
    check_execution(ok, StudyExecutor())
    section = study_of(
        proto,
        vary={"masses.payload": [0.5, 1.0]},
        execution={"perturb": {"masses.payload": "+20%"}},
    )
    check_execution(section, StudyExecutor())
    bad = study_of(
        proto, vary={"masses.payload": [1.0, 0.0], "execution.perturb.masses.payload": ["+20%"]}
    )
    with pytest.raises(ProblemError) as e:
        check_execution(bad, StudyExecutor())
    assert e.value.key == "execution.perturb.masses.payload" and "study point 1" in e.value.reason


def test_an_execution_that_fails_in_its_point_is_the_rows_error(proto, tmp_path):
    """+20 % is valid on a base problem with a payload, not in a point that sets none: the
    plan is kept, the execution's error is the row's, and a rerun takes it from the journal.
    """
    from capaman_nlp.sim import StudyExecutor

    study = {
        "name": "e",
        "problem": proto.replace({"masses.payload": 0.5}),
        "model": "simplified",
        "vary": {"masses.payload": [0.0], "execution.perturb.masses.payload": ["+20%"]},
    }
    rows = sweep(study, out=tmp_path / "o", plots=False, executor=StudyExecutor())
    assert rows[0]["ok"] and "execution" not in rows[0]
    assert rows[0]["execution_error"].startswith("execution.perturb.masses.payload = '+20%'")
    with open(tmp_path / "o" / "table.csv") as fh:
        assert "relative change of a zero value" in next(csv.DictReader(fh))["execution_error"]
    again = sweep(study, out=tmp_path / "o", plots=False, executor=StudyExecutor())
    assert again[0].journaled and again[0]["wall_s"] == rows[0]["wall_s"]


def test_the_execution_section_is_part_of_the_studys_hash(proto):
    a, b = study_of(proto), study_of(proto, execution={"settle": 0.1})
    assert (
        a["points"] == b["points"] and a["hash"] != b["hash"]
    )  # never resume one's journal as the other's
