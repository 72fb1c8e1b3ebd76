"""Robust planning over machine scenarios: the schema, the NLP's structure, the plan that
holds on every machine where the nominal plan breaks a limit, and the objective modes.

The machine: the prototype (simplified model, a single move) with +-0.53 N m drives. Its
heaviest scenario carries 1 kg: holding the start pose then takes 0.512 N m on leg 2 (so
a plan exists), and the plan optimal for the empty platform peaks at 0.546 N m on it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from helpers import cli, one_line_error, write_file

from capaman_nlp import Planner, ProblemError, solve
from capaman_nlp.problem import load_problem
from capaman_nlp.problem.problem import problem_from_dict
from capaman_nlp.problem.scenarios import MAX_RANGE_KEYS
from capaman_nlp.reports.loading import load_solution
from capaman_nlp.reports.solution_files import save_solution
from capaman_nlp.transcription import build_nlp, machine_sets

LIMIT = 0.53  # N m, every leg
HEAVY = [{"name": "heavy", "masses.payload": 1.0}]


@pytest.fixture(scope="module")
def base():
    return load_problem("capaman_prototype").replace({"limits.torque": [-LIMIT, LIMIT]})


@pytest.fixture(scope="module")
def nominal_plan(base):
    return solve(base, model="simplified", start="initial")


@pytest.fixture(scope="module")
def robust(base):
    problem = base.replace({"scenarios": HEAVY})
    return problem, solve(problem, model="simplified", start="initial")


def _check(sol, name):
    return next(c for c in sol.verification.scenarios if c["name"] == name)


# ------------------------------------------------------------------ the schema
def test_a_list_gives_the_nominal_and_each_scenario_with_its_parameters(base):
    p = base.replace(
        {
            "scenarios": [
                {"name": "heavy", "masses.payload": 1.0},
                {"name": "light", "masses": {"platform": 2.5}},
            ]
        }
    )
    names = [n for n, _ in p.machines]
    assert names == ["nominal", "heavy", "light"]
    M = [m.model_parameters[5] for _, m in p.machines]  # platform + payload [kg]
    assert M == pytest.approx([2.912, 3.912, 2.5])
    # the default plate inertia follows the light platform's mass
    assert p.scenario("light").inertia[2] == pytest.approx(2.5 * 0.1095**2 / 4)
    assert p.scenario("heavy").inertia == p.inertia  # a payload is a point mass at P


def test_a_box_expands_to_its_corners_plus_the_nominal(base):
    p = base.replace(
        {"scenarios": {"ranges": {"masses.payload": [0.0, 1.0], "geometry": {"h": [0.114, 0.118]}}}}
    )
    assert len(p.machines) == 2**2 + 1
    got = sorted((round(m.masses.payload, 3), round(m.geometry.h, 3)) for _, m in p.machines[1:])
    assert got == [(0.0, 0.114), (0.0, 0.118), (1.0, 0.114), (1.0, 0.118)]
    assert p.machines[0][1] is p


def test_too_many_ranges_are_refused_with_how_to_give_a_list(base):
    keys = ["masses.payload", "masses.platform", "masses.bar", "masses.crank", "gravity"][
        : MAX_RANGE_KEYS + 1
    ]
    box = {k: [0.1, 0.2] if k != "gravity" else [9.7, 9.9] for k in keys}
    with pytest.raises(ProblemError) as e:
        base.replace({"scenarios": {"ranges": box}})
    assert (
        e.value.key == "scenarios.ranges"
        and "list" in e.value.reason
        and "32 corners" in e.value.reason
    )


@pytest.mark.parametrize(
    "scenarios, key",
    [
        ([{"name": "x", "limits.torque": [1, 2]}], "scenarios.0.limits.torque"),
        ([{"name": "x", "masses.foo": 1.0}], "scenarios.0.masses.foo"),
        ([{"name": "x", "masses.payload": -1.0}], "scenarios.0.masses.payload"),
        ([{"name": "x", "actuators.limits.current": 1.0}], "scenarios.0.actuators.limits.current"),
        ([{"name": "nominal", "masses.payload": 1.0}], "scenarios.0.name"),
        ([{"name": "a"}, {"name": "a"}], "scenarios.1.name"),
        ([{"masses.payload": 1.0}], "scenarios.0.name"),
        ([], "scenarios"),
        ({"ranges": {"masses.payload": [1.0]}}, "scenarios.ranges.masses.payload"),
        (
            {"ranges": {"trajectory.initial_time": [0.2, 0.3]}},
            "scenarios.ranges.trajectory.initial_time",
        ),
        ({"corners": {}}, "scenarios"),
    ],
)
def test_bad_scenarios_name_their_key(base, scenarios, key):
    with pytest.raises(ProblemError) as e:
        base.replace({"scenarios": scenarios})
    assert e.value.key == key


@pytest.mark.parametrize(
    "change, key",
    [
        ({"platform_inertia": [1e-3, 1e-3, 1.0]}, "scenarios.0.platform_inertia"),
        ({"platform_inertia.2": 1.0}, "scenarios.0"),
    ],
)
def test_a_scenario_invalid_as_a_whole_machine_names_the_scenario(base, change, key):
    """Each scenario is validated as a problem: here its inertia breaks the triangle inequality."""
    with pytest.raises(ProblemError) as e:
        base.replace({"scenarios": [{"name": "odd", **change}]})
    assert e.value.key == key and "'odd'" in e.value.reason and "triangle" in e.value.reason


def test_a_robust_objective_needs_scenarios(base):
    with pytest.raises(ProblemError) as e:
        base.replace({"objective.scenarios": "worst"})
    assert e.value.key == "objective.scenarios"


def test_bad_scenario_keys_exit_2_and_write_nothing(tmp_path, base):
    d = base.to_dict()
    d["scenarios"] = [{"name": "x", "limits.time": [0.1, 0.2]}]
    path = write_file(tmp_path, "bad.yaml", yaml.safe_dump(d))
    r = cli("solve", "--problem", path, "--out", str(tmp_path / "out"))
    one_line_error(r, "scenarios.0.limits.time")
    assert not (tmp_path / "out").exists()


def test_the_section_round_trips_and_its_values_are_sweepable(base):
    p = base.replace({"scenarios": {"ranges": {"masses.payload": [0.0, 1.0]}}})
    again = problem_from_dict(p.to_dict())
    assert [m.model_parameters.tolist() for _, m in again.machines] == [
        m.model_parameters.tolist() for _, m in p.machines
    ]
    wider = p.replace({"scenarios.ranges.masses.payload.1": 2.0})
    assert max(m.masses.payload for _, m in wider.machines) == 2.0
    listed = base.replace({"scenarios": HEAVY}).replace({"scenarios.0.masses.payload": 0.5})
    assert listed.scenario("heavy").masses.payload == 0.5
    assert listed.nominal().scenarios is None


# ------------------------------------------------------------------ the NLP
def test_rows_are_added_only_where_a_scenario_can_differ(base):
    one = build_nlp(base, "simplified")
    mass = build_nlp(base.replace({"scenarios": HEAVY}), "simplified")
    geo = build_nlp(
        base.replace({"scenarios": [{"name": "long", "geometry.h": 0.118}]}), "simplified"
    )
    cols = {
        name: {g: nlp.groups.entries[g][1][1] for g in ("torque", "stroke", "reach", "velocity")}
        for name, nlp in (("one", one), ("mass", mass), ("geo", geo))
    }
    assert cols["mass"]["torque"] == 2 * cols["one"]["torque"]
    assert (
        cols["mass"]["stroke"] == cols["one"]["stroke"]
        and cols["mass"]["reach"] == cols["one"]["reach"]
    )
    assert (
        cols["geo"]["stroke"] == 2 * cols["one"]["stroke"]
        and cols["geo"]["torque"] == 2 * cols["one"]["torque"]
    )
    assert cols["geo"]["velocity"] == cols["mass"]["velocity"] == cols["one"]["velocity"]
    # a scenario that changes nothing adds no rows at all
    same = build_nlp(base.replace({"scenarios": [{"name": "same"}]}), "simplified")
    assert same.groups.size == one.groups.size


def test_the_energy_term_takes_one_split_per_machine_it_counts(base):
    p = base.replace({"scenarios": HEAVY})
    N = build_nlp(base, "simplified").blocks.entries["pp"][1][1]
    for mode, k in (("nominal", 1), ("worst", 2), ("mean", 2)):
        nlp = build_nlp(p.replace({"objective.scenarios": mode}), "simplified")
        assert nlp.blocks.entries["pp"][1][1] == k * N
        assert ("Ew" in nlp.blocks.entries) == (mode == "worst") == ("worst" in nlp.groups.entries)
    assert machine_sets(p)["energy"] == (0,)


def test_each_scenario_is_its_own_parameters_so_a_sweep_rebuilds_nothing(base):
    p = base.replace({"scenarios": HEAVY})
    planner = Planner(p, "simplified")
    q = p.replace({"scenarios.0.masses.payload": 0.5})
    vals = planner.nlp.with_problem(q)[0]
    M = vals[planner.nlp.params.slice("scen_model")][5]
    assert M == pytest.approx(2.912 + 0.5)
    with pytest.raises(ProblemError):  # another structure
        planner.nlp.with_problem(p.replace({"scenarios": [{"name": "long", "geometry.h": 0.118}]}))


# ------------------------------------------------------------------ the plans
def test_the_nominal_plan_breaks_the_heavy_torque_limit_and_the_robust_plan_holds_it(
    base, nominal_plan, robust
):
    problem, sol = robust
    assert nominal_plan.status == "optimal"
    checked = Planner(problem, "simplified").as_solution(
        problem,
        nominal_plan.control_points,
        nominal_plan.travel_time,
        nominal_plan.status,
        nominal_plan.solver,
    )
    assert "torque" in checked.verification.violated and not checked.verification.ok
    assert (
        _check(checked, "heavy")["violated"] == ["torque"]
        and _check(checked, "nominal")["violated"] == []
    )
    assert max(_check(checked, "heavy")["peak_torque_Nm"]) > LIMIT + 0.01
    assert sol.status == "optimal" and sol.verification.ok
    for name in ("nominal", "heavy"):
        assert _check(sol, name)["violated"] == []
        assert max(_check(sol, name)["peak_torque_Nm"]) <= LIMIT * (1 + 1e-6)
    # the limit binds on the heavy machine, and the plan pays for it in time
    assert {c.scenario for c in sol.active_constraints if c.kind == "torque"} == {"heavy"}
    assert sol.optimal.Tt > nominal_plan.optimal.Tt
    assert sol.optimal.f > nominal_plan.optimal.f


def test_a_scenario_equal_to_the_nominal_gives_the_nominal_optimum(base, nominal_plan):
    for same in ([{"name": "same"}], [{"name": "same", "masses.payload": 0.0}]):
        sol = solve(base.replace({"scenarios": same}), model="simplified", start="initial")
        assert sol.optimal.f == pytest.approx(nominal_plan.optimal.f, abs=1e-8)


def test_worst_lies_between_the_nominal_optimum_and_the_nominal_plan_on_the_worst_machine(base):
    """Without the torque limit the nominal plan is feasible on every machine, so f of the
    worst-case problem is at most its value there, and at least the nominal optimum (the
    worst energy of any plan is at least its nominal energy).
    """
    free = base.replace({"limits": {**base.to_dict()["limits"], "torque": None}})
    worst = free.replace({"scenarios": HEAVY, "objective.scenarios": "worst"})
    nom = solve(free, model="simplified", start="initial")
    sol = solve(worst, model="simplified", start="initial")
    planner = Planner(worst, "simplified")
    at_nominal_plan = planner.nlp.metrics(nom.control_points, nom.travel_time)
    assert nom.optimal.f <= sol.optimal.f + 1e-9
    assert sol.optimal.f <= at_nominal_plan.f + 1e-9
    energies = [c["energy_J"] for c in sol.verification.scenarios]
    assert sol.optimal.E == pytest.approx(max(energies), rel=1e-3)  # E is the worst machine's


def test_mean_takes_the_mean_energy(base):
    p = base.replace({"scenarios": HEAVY, "objective.scenarios": "mean"})
    sol = solve(p, model="simplified", start="initial")
    e = [c["energy_quadrature_J"] for c in sol.verification.scenarios]
    assert sol.optimal.E == pytest.approx(np.mean(e), rel=1e-9)


def test_a_scenario_that_cannot_hold_its_rest_pose_is_proven_infeasible_by_name(base):
    p = base.replace({"scenarios": [{"name": "crate", "masses.payload": 3.0}]})
    sol = solve(p, model="simplified", start="initial")
    assert sol.status == "infeasible" and "crate" in sol.solver.return_status


def test_solution_files_carry_every_scenario(tmp_path, robust):
    problem, sol = robust
    out = tmp_path / "r"
    save_solution(sol, out, plots=False)
    again = load_solution(out)
    assert [c["name"] for c in again.verification.scenarios] == ["nominal", "heavy"]
    assert again.active_constraints[0].scenario == "heavy"
    text = (out / "summary.md").read_text()
    table = text[text.index("## Scenarios") : text.index("## Active constraints")]
    assert "| heavy | masses.payload = 1.0 |" in table and "limits.torque.1" in table


def test_the_torque_figure_draws_the_plan_on_every_scenario(robust):
    from capaman_nlp.reports.figures import figure_data, torques_figure

    _, sol = robust
    data = figure_data(sol)
    assert [name for name, _, _ in data["scenario_tau"]] == ["heavy"]
    peak = np.abs(data["scenario_tau"][0][2]).max()
    assert LIMIT * 0.99 < peak <= LIMIT * (1 + 1e-6)  # the heavy machine's torque, at its limit
    fig = torques_figure(data)
    labels = [line.get_label() for line in fig.axes[1].get_lines()]
    assert "plan, scenario heavy" in labels


# ------------------------------------------------------------------ studies and sensitivities
@pytest.mark.slow
def test_a_scenario_key_has_a_sensitivity_that_finite_differences_confirm(base):
    from capaman_nlp.studies import default_keys, sensitivity
    from capaman_nlp.studies.study import with_reference

    p = base.replace({"scenarios": HEAVY})
    assert "scenarios.0.masses.payload" in default_keys(p)
    _, (s,) = sensitivity(p, "simplified", keys=["scenarios.0.masses.payload"])
    assert s.unit == "kg" and s.df_dp > 0.05  # a heavier part costs: the limit binds on it
    q, h = with_reference(p, "simplified"), 1e-3  # the normalisers of the sensitivity, held
    f = [
        solve(
            q.replace({"scenarios.0.masses.payload": 1.0 + d}), model="simplified", start="initial"
        ).optimal.f
        for d in (h, -h)
    ]
    assert s.df_dp == pytest.approx((f[0] - f[1]) / (2 * h), rel=0.02)


@pytest.mark.slow
def test_a_study_sets_the_robust_plan_beside_the_nominal_plan(base, tmp_path):
    from capaman_nlp.studies import sweep

    study = {
        "name": "price",
        "problem": base.replace({"scenarios": HEAVY}).to_dict(),
        "model": "simplified",
        "vary": {"scenarios.0.masses.payload": [0.0, 1.0]},
        "compare": "nominal",
    }
    rows = [r.to_row() for r in sweep(study, out=tmp_path / "price")]
    light, heavy = rows
    assert light["nominal plan violates"] == "none" and light[
        "price of robustness f [%]"
    ] == pytest.approx(0, abs=1e-6)
    assert (
        heavy["nominal plan violates"] == "heavy: torque"
        and heavy["nominal torque excess [N m]"] > 0.01
    )
    assert heavy["price of robustness f [%]"] > 0 and heavy["Tt [s]"] > heavy["nominal Tt [s]"]
    assert heavy["ok"] and (tmp_path / "price" / "robustness.png").exists()
    assert "## The price of robustness" in (tmp_path / "price" / "summary.md").read_text()


def test_compare_needs_a_robust_base_problem(base):
    from capaman_nlp.studies import resolve_study

    with pytest.raises(ProblemError) as e:
        resolve_study(
            {"problem": base.to_dict(), "vary": {"masses.payload": [0.0]}, "compare": "nominal"}
        )
    assert e.value.key == "study.compare"
    with pytest.raises(ProblemError):
        resolve_study(
            {
                "problem": base.replace({"scenarios": HEAVY}).to_dict(),
                "vary": {"masses.payload": [0.0]},
                "compare": "worst",
            }
        )


# ------------------------------------------------------------------ execution
@pytest.mark.slow  # four MuJoCo runs at a fine step, ~20 s
def test_replay_runs_a_robust_plan_on_a_scenario_machine(tmp_path, robust, nominal_plan):
    """On the heavy machine the robust plan's torque rides its limit; in closed loop the
    feedback has no headroom left and is clipped there by a hair, while the nominal plan,
    checked on the same machine, needs far more than the drive has.
    """
    pytest.importorskip("mujoco")
    from capaman_nlp.sim.replay_report import replay_solution_dir

    problem, sol = robust
    nominal_on_all = Planner(problem, "simplified").as_solution(
        problem,
        nominal_plan.control_points,
        nominal_plan.travel_time,
        nominal_plan.status,
        nominal_plan.solver,
    )
    # the simplified mechanism's 1 g legs are stiff: with the 1 kg part its open-loop error at the
    # default step (5e-5 s) is 0.02 deg, above the 0.01 deg tolerance; it falls as dt^2
    settings = {"settle": 0.05, "mechanism": "simplified"}  # the mechanism the plans were made for
    runs = {}
    for name, plan in (("robust", sol), ("nominal", nominal_on_all)):
        save_solution(plan, tmp_path / name, plots=False)
        text, ok = replay_solution_dir(
            tmp_path / name,
            out=tmp_path / f"{name}-heavy",
            dt=2.5e-5,
            force=True,
            execution=settings,
            scenario="heavy",
        )
        assert ok and "On scenario 'heavy'" in text
        runs[name] = json.loads((tmp_path / f"{name}-heavy" / "replay.json").read_text())[
            "execution"
        ]
    robust_run, nominal_run = runs["robust"], runs["nominal"]
    assert LIMIT * 0.99 < max(robust_run["peak_torque"]) <= LIMIT * (1 + 1e-6)
    assert max(robust_run["saturation_max"]) < 0.02 and max(robust_run["saturated_s"]) < 0.1
    assert max(nominal_run["saturation_max"]) > 3 * max(robust_run["saturation_max"])
    assert max(nominal_run["saturated_s"]) > max(robust_run["saturated_s"])
    r = cli("replay", str(tmp_path / "robust"), "--scenario", "bogus", "--out", str(tmp_path / "x"))
    one_line_error(r, "--scenario", "bogus", "heavy")
    assert not (tmp_path / "x").exists()


def test_inspect_lists_the_machines():
    r = cli("inspect", "--problem", "pick_and_place_payloads")
    assert r.returncode == 0
    assert "scenarios: 3 machines" in r.stdout and "payload=1: masses.payload = 1.0" in r.stdout
