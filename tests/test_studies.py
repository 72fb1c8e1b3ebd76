"""Studies: sensitivities against finite differences of re-solves, sweeps (workers,
resume, Dask), epsilon-constraint fronts and study-file validation.
"""

from __future__ import annotations

import json
import time

import pytest
from helpers import PROTO, ROOT, cli, one_line_error, write_file

from capaman_nlp import ProblemError, sensitivity, sweep
from capaman_nlp.planning import Planner
from capaman_nlp.studies import resolve_study, run_block


def fd_of_resolves(problem, model, sol, key, value, rel_step=1e-3):
    planner = Planner(problem, model)
    h = rel_step * max(abs(value), 1e-2)
    f = [
        planner.solve(
            problem.replace({key: value + s * h}), guess=(sol.control_points, sol.travel_time)
        ).optimal.f
        for s in (1, -1)
    ]
    return (f[0] - f[1]) / (2 * h)


@pytest.mark.slow
def test_sensitivities_match_finite_differences_of_resolves(proto):
    """Time bound active (Tt <= 0.25 s binds); others through the parameters."""
    problem = proto.replace({"limits.time": [0.1, 0.25]})
    sol, sens = sensitivity(problem, "complete", start="initial", metrics=False)
    by = {s.key: s for s in sens}
    assert any(c.name == "limits.time.1" for c in sol.active_constraints)
    assert sol.problem.objective.reference is not None  # E0, J0 held at the base's
    for key in (
        "masses.platform",
        "masses.coupler",
        "geometry.b",
        "gravity",
        "objective.weights.0",
        "limits.time.1",
        "trajectory.initial_time",
    ):
        fd = fd_of_resolves(sol.problem, "complete", sol, key, by[key].value)
        assert by[key].df_dp == pytest.approx(fd, rel=1e-3), key
    # inactive limits: exactly zero
    for key in (
        "limits.time.0",
        "limits.alpha_deg.0.0",
        "limits.alpha_deg.1.1",
        "limits.torque.2.1",
    ):
        assert by[key].df_dp == 0.0


def test_torque_limit_sensitivity(robust):
    """A time-heavy plan of the robust machine rides its torque limits at t = 0 and t = Tt."""
    problem = robust.replace(
        {
            "limits.torque": [-40, 40],
            "objective.weights": [0.05, 0.9, 0.05],
            "trajectory.boundary": "velocity",
            "trajectory.control_points": 8,
        }
    )
    sol, sens = sensitivity(
        problem,
        "simplified",
        start="initial",
        keys=["limits.torque.1.1", "limits.torque.2.1", "masses.platform"],
    )
    assert sol.ok
    for s in sens:
        fd = fd_of_resolves(sol.problem, "simplified", sol, s.key, s.value)
        assert s.df_dp == pytest.approx(fd, rel=1e-3), s.key
    assert sens[0].df_dp < 0  # raising an upper torque limit lowers f*


SMALL = {
    "problem": None,
    "model": "simplified",
    "vary": {"objective.weights": [[0.3, 0.3, 0.4], [0.5, 0.2, 0.3]], "limits.time.1": [0.4, 0.5]},
    "block": 2,
}


def small(problem):
    return dict(SMALL, problem=problem)


def strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.mark.slow
def test_one_and_two_workers_give_the_same_table(proto, tmp_path):
    a = sweep(small(proto), workers=1, out=tmp_path / "a")
    b = sweep(small(proto), workers=2, out=tmp_path / "b")
    assert len(a) == 4 and all(r["ok"] for r in a)
    assert strip(a) == strip(b)
    assert json.loads((tmp_path / "a" / "table.json").read_text())[0]["f"] == a[0]["f"]
    assert not (tmp_path / "a.partial").exists()
    for name in (
        "pareto.png",
        "param_limits.time.1.png",
    ):  # drawn by the plot worker, in two processes
        assert (tmp_path / "a" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (tmp_path / "b" / name).exists()
    c = sweep(small(proto), workers=1, out=tmp_path / "c", plots=False)
    assert strip(c) == strip(a) and not list((tmp_path / "c").glob("*.png"))


@pytest.mark.slow
def test_resume_does_not_recompute_finished_points(proto, tmp_path):
    study = resolve_study(small(proto))
    out = tmp_path / "run"
    work = tmp_path / "run.partial"
    (work / "points").mkdir(parents=True)
    (work / "study.json").write_text(json.dumps({"hash": study["hash"]}))
    first = run_block(study, [0, 1], str(work))  # "interrupted" after one block
    rows = sweep(study, out=out)
    assert [r["wall_s"] for r in rows[:2]] == [r["wall_s"] for r in first]
    assert "2 solved in this run" in (out / "summary.md").read_text()  # the rate is over those two
    again = sweep(study, out=out)  # finished: nothing recomputed
    assert [r["wall_s"] for r in again] == [r["wall_s"] for r in rows]
    # it used to report "0.0 s wall (180 points/s)" as if it had solved them all
    assert "0 solved in this run" in (out / "summary.md").read_text()
    assert "4 taken from the journal of an earlier run" in (out / "summary.md").read_text()


@pytest.mark.slow
def test_dask_matches_serial(proto, tmp_path):
    """Two threads in one worker run the two blocks at once: each needs a planner of its own
    (one shared planner corrupted CasADi's memory and crashed).
    """
    distributed = pytest.importorskip("distributed")
    serial = sweep(small(proto), out=tmp_path / "s")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        rows = sweep(small(proto), out=tmp_path / "d", dask=client)
    assert strip(rows) == strip(serial)


@pytest.mark.slow
def test_epsilon_constraint_front(proto, tmp_path):
    study = {
        "problem": proto,
        "model": "simplified",
        "mode": "epsilon",
        "epsilon": {"jerk": [150.0, 400.0], "time": [0.4]},
    }
    rows = sweep(study, out=tmp_path / "eps")
    for r in rows:
        assert r["ok"]
        assert r["J"] <= r["point"]["epsilon.jerk"] * (1 + 1e-6) and r["Tt"] <= 0.4 + 1e-9
    assert rows[1]["E"] <= rows[0]["E"] + 1e-12  # a looser jerk bound cannot cost energy


@pytest.mark.parametrize(
    "change,key",
    [
        ({"colour": 1}, "study.colour"),
        ({"vary": {"masses.platform": {"range": [1, 2]}}}, "study.vary.masses.platform"),
        ({"vary": {"masses.platfrom": [1.0]}}, "masses.platfrom"),
        ({"vary": {"masses.platform": [-1.0]}}, "masses.platform"),
        ({"vary": {"limits.time.1": {"simplex": 0.1}}}, "study.vary.limits.time.1"),
        ({"mode": "epsilon", "epsilon": {}}, "study.epsilon"),
        (
            {"combine": "zip", "vary": {"masses.bar": [1.0], "masses.crank": [1.0, 2.0]}},
            "study.combine",
        ),
    ],
)
def test_bad_studies_name_the_key(proto, change, key):
    data = {**small(proto), **change}
    with pytest.raises(ProblemError) as e:
        resolve_study(data)
    assert e.value.key == key


@pytest.mark.slow
def test_cli_sweep_and_sensitivity(tmp_path):

    study = tmp_path / "s.yaml"
    study.write_text(
        f"problem: {ROOT / 'problems' / 'capaman_prototype.yaml'}\nmodel: simplified\n"
        "vary:\n  limits.time.1: [0.3, 0.5]\n"
    )
    r = cli("sweep", str(study), "--out", str(tmp_path / "sw"), cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "2 points (2 optimal; 2 verified)" in r.stdout
    rows = json.loads((tmp_path / "sw" / "table.json").read_text())
    assert [row["limits.time.1"] for row in rows] == [0.3, 0.5]
    r = cli(
        "sensitivity",
        "--model",
        "simplified",
        "--start",
        "initial",
        "--key",
        "masses.platform",
        "--key",
        "limits.time.1",
        "--out",
        str(tmp_path / "se"),
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / "se" / "sensitivity.json").read_text())
    assert set(d["parameters"]) == {"masses.platform", "limits.time.1"}
    assert d["parameters"]["masses.platform"]["unit"] == "kg"
    bad = cli(
        "sensitivity",
        "--key",
        "masses.nothing",
        "--start",
        "initial",
        "--out",
        str(tmp_path / "bad"),
        cwd=ROOT,
    )
    assert (
        bad.returncode == 2 and "masses.nothing" in bad.stderr and not (tmp_path / "bad").exists()
    )


def test_sensitivities_obey_scaling_invariants(robust):
    """F is homogeneous of degree 1 in the weights: sum_k K_k df*/dK_k = f* (Euler); and
    scaling every mass (with the plate inertia that follows it) scales every torque, so E:
    with E0 re-computed per problem f* does not change (sum_m m df*/dm = 0); with E0 held
    fixed, sum_m m df*/dm = K1 E*/E0.
    """
    sol, sens = sensitivity(
        robust, "complete", start="initial", fixed_reference=False, metrics=False
    )
    by = {s.key: s for s in sens}
    euler = sum(by[f"objective.weights.{k}"].elasticity for k in range(3))
    assert euler == pytest.approx(sol.kkt.f, rel=1e-7)  # the NLP objective, to IPOPT tol
    assert sol.kkt.f == pytest.approx(sol.optimal.f, rel=1e-6)  # split tight to IPOPT tol
    masses = sum(by[f"masses.{k}"].elasticity for k in ("platform", "crank", "coupler", "bar"))
    assert abs(masses) < 1e-7 * sol.optimal.f
    fixed, sens = sensitivity(
        robust,
        "complete",
        start="initial",
        metrics=False,
        keys=[f"masses.{k}" for k in ("platform", "crank", "coupler", "bar")],
    )
    K1, E0 = robust.objective.weights[0], fixed.problem.objective.reference["energy"]
    assert sum(s.elasticity for s in sens) == pytest.approx(K1 * fixed.optimal.E / E0, rel=1e-5)


def test_with_fixed_references_a_heavier_payload_costs_more(proto):
    """f* and E* rise with the payload once E0, J0 are the base problem's (they fell before:
    each point divided by its own E0).
    """
    problem = proto.replace({"masses.payload": 1.0})
    sol, sens = sensitivity(problem, "complete", start="initial", keys=["masses.payload"])
    s = sens[0]
    assert s.df_dp > 0 and s.dE_dp > 0
    assert s.df_dp == pytest.approx(
        fd_of_resolves(sol.problem, "complete", sol, s.key, s.value), rel=1e-3
    )
    planner = Planner(sol.problem, "complete")
    E = [
        planner.solve(
            sol.problem.replace({s.key: s.value + d}), guess=(sol.control_points, sol.travel_time)
        ).optimal.E
        for d in (0.01, -0.01)
    ]
    assert s.dE_dp == pytest.approx((E[0] - E[1]) / 0.02, rel=2e-2)


@pytest.mark.slow
def test_an_epsilon_point_lists_the_jerk_bound_it_sits_on(proto):
    """J <= 400 binds and Tt ends at 0.388 s, below its 0.4 s bound (the paper's ends, where
    main once listed the time limit, multiplier 2e-7, and not the jerk bound).
    """
    paper = proto.replace({"trajectory.boundary": "velocity", "trajectory.control_points": 8})
    planner = Planner(paper, "complete")
    sol = planner.solve(
        paper.replace({"objective.weights": [1.0, 0.0, 0.0], "limits.time.1": 0.4}), jerk_max=400.0
    )
    assert sol.ok and sol.optimal.J == pytest.approx(400.0, rel=1e-6) and sol.optimal.Tt < 0.395
    names = [c.name for c in sol.active_constraints]
    assert names == ["epsilon.jerk"]
    assert sol.active_constraints[0].df_dlimit < 0  # a looser jerk bound lowers E*


def test_a_point_the_problem_rejects_stops_the_study_before_any_solve(proto, tmp_path):
    """Start at 70 deg: a crank-angle limit above it makes that point invalid; the study is
    refused before anything runs, naming the key and the point.
    """
    study = {
        "problem": proto,
        "model": "simplified",
        "vary": {"limits.alpha_deg.0.0": [60.0, 75.0]},
    }
    with pytest.raises(ProblemError) as e:
        sweep(study, out=tmp_path / "o")
    assert e.value.key == "trajectory.start_deg.0" and "study point 1" in str(e.value)
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.partial").exists()


@pytest.mark.slow
def test_a_point_that_raises_while_solving_is_a_row(proto, tmp_path, monkeypatch):
    import capaman_nlp.studies.runner as runner

    real = runner.Planner.solve
    calls = []

    def flaky(self, problem=None, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("solver blew up")
        return real(self, problem, **kw)

    monkeypatch.setattr(runner.Planner, "solve", flaky)
    study = {"problem": proto, "model": "simplified", "vary": {"masses.payload": [0.0, 0.5, 1.0]}}
    rows = sweep(study, out=tmp_path / "o")
    assert [r["status"] for r in rows] == ["optimal", "error", "optimal"]
    assert "solver blew up" in rows[1]["error"]
    table = json.loads((tmp_path / "o" / "table.json").read_text())
    assert table[1]["f"] is None  # strict JSON: NaN is written as null


def test_a_neighbour_pinned_otherwise_lends_its_plan_not_its_multipliers(
    proto, tmp_path, monkeypatch
):
    """K3 = 0 pins J and leaves out the jerk rows: the multipliers of a neighbour across that
    change belong to other rows (such warm starts ran into their iteration limit in the
    weight sweep), so the planner starts the point from the neighbour's plan alone
    (Planner._warm_start compares the pins of its last solution); a neighbour pinned alike
    lends its multipliers too.
    """
    real_solve, real_pass = Planner.solve, Planner._pass
    first_pass_warm: list[bool] = []
    passes: list[bool] = []

    def solve(self, *a, **k):
        passes.clear()
        sol = real_solve(self, *a, **k)
        first_pass_warm.append(passes[0])
        return sol

    def spy(self, nlp, rows, start, *a, **k):
        passes.append(start is not None)
        return real_pass(self, nlp, rows, start, *a, **k)

    monkeypatch.setattr(Planner, "solve", solve)
    monkeypatch.setattr(Planner, "_pass", spy)
    weights = [[0.2, 0.7, 0.1], [0.2, 0.6, 0.2], [0.2, 0.8, 0.0], [0.3, 0.7, 0.0]]
    study = resolve_study(
        {"problem": proto, "model": "simplified", "vary": {"objective.weights": weights}}
    )
    (tmp_path / "points").mkdir()
    rows = run_block(study, [0, 1, 2, 3], str(tmp_path))
    assert all(r["ok"] for r in rows)
    assert [r["start"] for r in rows] == ["base", "neighbour", "neighbour", "neighbour"]
    # cold; warm (same pins); the plan alone (K3 -> 0 pins J); warm (both K3 = 0)
    assert first_pass_warm == [False, True, False, True]


# ----------------------------------------------------------------------- studies
MALFORMED_STUDIES = {
    "vary_a_list": ("vary: [1, 2]\n", "study.vary"),
    "vary_a_string": ("vary: payload\n", "study.vary"),
    "bad_value_in_list": ("vary:\n  masses.payload: [0.0, abc, 1.0]\n", "masses.payload"),
    "negative_in_list": ("vary:\n  masses.payload: [0.0, -1.0]\n", "masses.payload"),
    "range_huge": (
        "vary:\n  masses.payload: {range: [0, 1, 100000000]}\n",
        "study.vary.masses.payload",
    ),
    "range_strings": ("vary:\n  masses.payload: {range: [a, b, 3]}\n", "study.vary.masses.payload"),
    "simplex_tiny": (
        "vary:\n  objective.weights: {simplex: 0.0001}\n",
        "study.vary.objective.weights",
    ),
    "product_too_big": (
        "vary:\n  masses.payload: {range: [0, 1, 1000]}\n  masses.bar: {range: [0.1, 1, 1000]}\n",
        "study.vary",
    ),
    "block_zero": ("block: 0\nvary:\n  masses.payload: [0.0]\n", "study.block"),
    "model_list": ("model: [complete]\nvary:\n  masses.payload: [0.0]\n", "study.model"),
    "epsilon_not_mapping": ("mode: epsilon\nepsilon: [1, 2]\n", "study.epsilon"),
    "epsilon_negative_jerk": ("mode: epsilon\nepsilon:\n  jerk: [-5]\n", "study.epsilon.jerk"),
    "epsilon_in_weighted": (
        "epsilon:\n  jerk: [100]\nvary:\n  masses.payload: [0.0]\n",
        "study.epsilon",
    ),
    "unknown_key": ("colour: red\nvary:\n  masses.payload: [0.0]\n", "study.colour"),
    "not_a_mapping": ("- 1\n- 2\n", "mapping"),
    "problem_missing": ("problem: nowhere.yaml\nvary:\n  masses.payload: [0.0]\n", "<file>"),
    "name_path": ("name: ../../x\nvary:\n  masses.payload: [0.0]\n", "study.name"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED_STUDIES))
def test_malformed_studies_exit_2_before_any_solve(tmp_path, case):
    body, word = MALFORMED_STUDIES[case]
    head = "" if "problem:" in body or case == "not_a_mapping" else f"problem: {PROTO}\n"
    if case != "not_a_mapping" and "model:" not in body:
        head += "model: simplified\n"
    path = write_file(tmp_path, "s.yaml", head + body)
    t = time.perf_counter()
    r = cli("sweep", path, "--out", str(tmp_path / "o"), cwd=tmp_path, timeout=60)
    one_line_error(r, word)
    assert time.perf_counter() - t < 20
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.partial").exists()
