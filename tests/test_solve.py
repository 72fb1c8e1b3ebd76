"""Solving: feasibility on the fine grid, the behaviour of the weights, infeasibility,
quadrature accuracy, re-solving one built NLP, result files and the CLI.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import PROBLEMS, ROOT, cli

from capaman_nlp import Planner, load_problem, save_solution, solve
from capaman_nlp.exceptions import OutputError
from capaman_nlp.model.sampling import fine_grid, sample
from capaman_nlp.reports.solution_files import solution_dict


@pytest.fixture(scope="module")
def planner(proto):
    return Planner(proto, "complete")


@pytest.fixture(scope="module")
def paper_solution(planner):
    return planner.solve()


def test_optimum_is_verified_and_better(paper_solution):
    s = paper_solution
    assert s.status == "optimal" and s.ok
    assert s.initial.f == 1.0
    assert s.optimal.f < 0.8
    assert max(s.verification.end_steps["acceleration"]) < 1e-9  # smooth ends by default
    assert max(s.verification.end_steps["torque"]) < 1e-9
    v = s.verification
    assert v.violated == [] and v.grid_points >= 0.9 * 1000 * s.travel_time
    assert v.alpha_rad == 0.0 and v.start_rad < 1e-12 and v.rest_end_rad_s < 1e-9
    assert s.solver.iterations <= 60


def test_quadrature_energy_within_one_percent_of_fine_grid(paper_solution):
    v = paper_solution.verification
    assert v.energy_rel_diff < 0.01
    assert paper_solution.optimal.E == pytest.approx(v.energy_fine_grid_J, rel=1e-3)


@pytest.mark.slow
def test_weights_drive_travel_time(planner, proto):
    fast = planner.solve(proto.replace({"objective.weights": [0, 1, 0]}))
    smooth = planner.solve(proto.replace({"objective.weights": [0, 0, 1]}))
    thrifty = planner.solve(proto.replace({"objective.weights": [1, 0, 0]}))
    for s in (fast, smooth, thrifty):
        assert s.ok, (s.status, s.verification.violated)
    assert fast.travel_time == pytest.approx(0.1, abs=1e-9)
    assert smooth.travel_time == pytest.approx(0.5, abs=1e-9)
    assert thrifty.optimal.E < min(fast.optimal.E, smooth.optimal.E)
    assert any(c.name == "limits.time.0" and c.df_dlimit > 0 for c in fast.active_constraints)
    # jerk-only: J = J0 (T0/Tt)^3 for the stretched initial path is beaten or matched
    assert smooth.optimal.J <= smooth.initial.J * (0.3 / 0.5) ** 3 * (1 + 1e-6)


def test_torque_limit_below_holding_torque_is_infeasible(planner, proto):
    # the static holding torque of leg 2 at the start is about 0.33 N m
    s = planner.solve(proto.replace({"limits.torque": [-0.05, 0.05]}))
    assert s.status == "infeasible" and not s.ok
    assert "torque" in s.verification.violated


def test_tightening_keeps_torque_inside_between_nodes(robust):
    """Time-optimal motion of the robust machine rides its torque limits: the node bounds
    are tightened until the 1 kHz grid is inside too.
    """
    pl = Planner(robust, "complete")
    s = pl.solve(robust.replace({"objective.weights": [0, 1, 0]}))
    assert s.ok
    S = sample(
        s.problem, "complete", s.control_points, s.travel_time, fine_grid(s.travel_time, 5000)
    )
    assert np.abs(S.tau).max() <= 250.0 * (1 + 1e-6)


def test_resolve_reuses_the_solver(planner, proto):
    solver = planner.solver
    a = planner.solve(proto.replace({"objective.weights": [0.5, 0.2, 0.3]}))
    assert planner.solver is solver and a.ok
    b = planner.solve(proto.replace({"objective.weights": [0.5, 0.2, 0.3]}))
    assert b.optimal.f == pytest.approx(a.optimal.f, rel=1e-12)


def test_solution_files(paper_solution, tmp_path):
    out = tmp_path / "run"
    save_solution(paper_solution, out, plots=False)
    d = json.loads((out / "solution.json").read_text())
    for key in (
        "problem",
        "model",
        "status",
        "solver",
        "control_points_rad",
        "knots",
        "degree",
        "travel_time",
        "initial",
        "optimal",
        "verification",
        "active_constraints",
    ):
        assert key in d
    for key in ("f", "E", "Tt", "J"):
        assert key in d["initial"] and key in d["optimal"]
    assert np.array(d["control_points_rad"]).shape == (
        3,
        paper_solution.problem.trajectory.control_points,
    )
    with open(out / "trajectory.csv") as fh:
        header = next(csv.reader(fh))
        rows = list(csv.reader(fh))
    assert header[0] == "t [s]" and "tau_2 [N m]" in header and "s_3 [m]" in header
    assert len(header) == 1 + 6 * 3 + 3 + 3
    assert all("[" in h for h in header)
    assert float(rows[-1][0]) == pytest.approx(d["travel_time"])
    # a rerun replaces only what this program wrote: a file of the user's there is refused, and kept
    (out / "stale.txt").write_text("old")
    with pytest.raises(OutputError, match="stale.txt"):
        save_solution(paper_solution, out, plots=False)
    assert (out / "stale.txt").read_text() == "old"
    (out / "stale.txt").unlink()
    save_solution(paper_solution, out, plots=False)
    assert sorted(p.name for p in out.iterdir()) == [
        ".capaman-manifest.json",
        "solution.json",
        "summary.md",
        "trajectory.csv",
    ]


def test_failed_save_leaves_the_old_folder(paper_solution, tmp_path, monkeypatch):
    out = tmp_path / "run"
    save_solution(paper_solution, out, plots=False)
    before = (out / "solution.json").read_text()
    import capaman_nlp.reports.solution_files as results

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(results, "trajectory_csv", boom)
    with pytest.raises(OSError):
        save_solution(paper_solution, out, plots=False)
    assert (out / "solution.json").read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_cli_solve_infeasible_exit_3(tmp_path):
    bad = tmp_path / "tight.yaml"
    bad.write_text(
        (PROBLEMS / "capaman_prototype.yaml")
        .read_text()
        .replace("torque: [-5.0, 5.0]", "torque: [-0.05, 0.05]")
    )
    out = tmp_path / "out"
    r = cli(
        "solve",
        "--problem",
        str(bad),
        "--out",
        str(out),
        "--model",
        "simplified",
        "--no-plots",
        "--start",
        "initial",
        cwd=ROOT,
    )
    assert r.returncode == 3, r.stderr
    assert "status: infeasible" in r.stdout and "Final value, INFEASIBLE" in r.stdout
    assert "Optimal value" not in r.stdout
    d = json.loads((out / "solution.json").read_text())
    assert d["status"] == "infeasible" and "torque" in d["verification"]["violated"]


@pytest.mark.slow
def test_cli_solve_writes_everything(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "capaman_nlp", "solve", "--model", "simplified", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    assert "Performance index" in r.stdout and "status: optimal" in r.stdout
    names = {p.name for p in out.iterdir()}
    assert {
        "solution.json",
        "trajectory.csv",
        "summary.md",
        "torques.png",
        "path.png",
        "angles.png",
        "jerk.png",
    } <= names


def test_api_solve(proto):
    s = solve(proto, "simplified", start="initial")
    assert s.ok and [st.stage for st in s.stages] == ["ipopt"]
    assert solution_dict(s)["optimal"]["f"] == s.optimal.f


def test_bad_strategy_names_are_input_errors(proto):
    from capaman_nlp import ProblemError

    for kw in ({"start": "random"}, {"solver": "slsqp"}, {"starts": 0}):
        with pytest.raises(ProblemError):
            solve(proto, "simplified", **kw)


def test_start_outside_the_stroke_is_reported_infeasible(proto):
    tight = proto.replace({"geometry.stroke": [-0.01, 0.01]})
    s = solve(tight, "simplified", start="initial")
    assert not s.ok and s.status in ("infeasible", "failed", "limit_violated")
    assert "stroke" in s.verification.violated


def test_ga_without_feasible_individual_is_honest(proto):
    from capaman_nlp import GASettings

    # 0.39 N m holds every pose (leg 2 needs 0.381 at the start) but hardly leaves room to move
    tight = proto.replace({"limits.torque": [-0.39, 0.39]})
    s = solve(tight, "simplified", solver="ga", ga=GASettings(population=30, generations=5))
    assert s.status == "infeasible" and not s.ok
    assert s.solver.return_status == "no_feasible_individual"


def test_signed_energy_warns_and_is_trajectory_independent(proto):
    from capaman_nlp.planning.planner import SignedEnergyWarning

    signed = proto.replace({"objective.energy": "signed", "objective.weights": [1.0, 0.0, 0.0]})
    pl = Planner(signed, "simplified")
    with pytest.warns(SignedEnergyWarning):
        a = pl.solve(signed)
    with pytest.warns(SignedEnergyWarning):
        b = pl.solve(signed.replace({"limits.time": [0.4, 0.5]}))
    # every rest-to-rest motion does the same signed work: the potential-energy change
    assert a.optimal.E == pytest.approx(b.optimal.E, rel=1e-6)
    assert a.optimal.f == pytest.approx(1.0, rel=1e-6)


def test_positive_energy_counts_motoring_work_only(proto):
    from capaman_nlp.model.dynamics import potential_energy

    pos = proto.replace({"objective.energy": "positive"})
    s = Planner(pos, "complete").solve(pos)
    a = Planner(proto, "complete").solve(proto)
    dV = potential_energy(proto, proto.end_rad) - potential_energy(proto, proto.start_rad)
    assert s.ok and dV > 0
    # motoring work >= the potential-energy gain, and never more than the absolute work
    assert dV * (1 - 1e-3) <= s.optimal.E <= a.optimal.E * (1 + 1e-9) + 1e-12


def test_failed_runs_write_strict_json(proto, tmp_path):
    """An infeasible GA run has NaN in its history: the file must still be strict JSON."""
    from capaman_nlp import GASettings

    tight = proto.replace({"limits.torque": [-0.05, 0.05]})
    s = solve(tight, "simplified", solver="ga", ga=GASettings(population=30, generations=3))
    save_solution(s, tmp_path / "o", plots=False)
    text = (tmp_path / "o" / "solution.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def test_motionless_problem_is_an_input_error(proto):
    from capaman_nlp import ProblemError

    with pytest.raises(ProblemError) as e:  # refused when the problem is built, before any solve
        proto.replace({"trajectory.end_deg": list(proto.trajectory.start_deg)})
    assert e.value.key == "trajectory.end_deg" and "must move" in e.value.reason


def test_a_planner_builds_only_the_ipopt_instance_its_solve_uses():
    """Minimum time pins J (K3 = 0) and frees the jerk rows: the instance built with the
    planner used to cover those rows too, and the first solve built a second one (0.1 s).
    """
    planner = Planner(load_problem("min_time"), "complete")
    built = planner.solver
    planner.solve(refine=0)
    assert len(planner._solvers) == 1 and next(iter(planner._solvers.values()))[1] is built


def test_ipopt_builds_its_limited_memory_update_in_the_spline_variables(proto, monkeypatch):
    """The limited-memory IPOPT is given NLP.quasi_newton_variables as its nonlinear
    variables, but not for a warm re-solve; the exact-Hessian one is not (its Hessian is
    exact everywhere).
    """
    import casadi as ca

    from capaman_nlp import Planner
    from capaman_nlp.transcription import build_nlp

    seen = {}
    real = ca.nlpsol

    def spy(name, plugin, d, opts):
        warm = "ipopt.warm_start_init_point" in opts
        seen[(opts.get("ipopt.hessian_approximation", "exact"), warm)] = opts
        return real(name, plugin, d, opts)

    monkeypatch.setattr(ca, "nlpsol", spy)
    for hessian in ("limited-memory", "exact"):
        planner = Planner(proto, "simplified", hessian=hessian, fallback=False)
        sol = planner.solve()
        planner.solve(guess=(sol.control_points, sol.travel_time))  # a warm re-solve
    lm = seen[("limited-memory", False)]
    mask = build_nlp(proto, "simplified", hessian="limited-memory").quasi_newton_variables
    assert lm["pass_nonlinear_variables"] is True and lm["nonlinear_variables"] == mask.tolist()
    # a warm re-solve (from an optimum and its multipliers) keeps the update over all of x
    assert "nonlinear_variables" not in seen[("limited-memory", True)]
    assert "nonlinear_variables" not in seen[("exact", False)]


def test_a_long_move_takes_iterations_by_its_size_not_by_luck():
    """The prototype's leg 2 travelling 50 deg at 12 control points (simplified model): 187
    IPOPT iterations (150 limited-memory, then the exact Hessian from the start) while the
    update spanned the power split's lifts too, 33 with it in the spline's variables; the
    same optimum as the exact Hessian's to IPOPT's tolerance (f 5e-7 lower, relative).
    """
    from capaman_nlp import load_problem, solve

    p = load_problem("capaman_prototype").replace(
        {
            "trajectory.end_deg": [88.0, 110.0, 98.0],
            "limits.time": [0.1, 1.0],
            "trajectory.initial_time": 0.6,
            "trajectory.control_points": 12,
        }
    )
    lm = solve(p, "simplified", start="initial")
    exact = solve(p, "simplified", start="initial", hessian="exact")
    assert lm.ok and lm.solver.fallback_from is None and lm.solver.iterations <= 50
    assert lm.solver.objective_nlp == pytest.approx(exact.solver.objective_nlp, rel=1e-6)


def test_warm_re_solves_keep_the_update_over_all_of_x(proto):
    """Three weight steps of a built planner, each warm from the last optimum and its
    multipliers (complete model): 4 + 6 + 6 iterations with the limited-memory update over
    all of x, 8 + 8 + 10 with it in the spline's variables only, as a cold solve has it.
    """
    from capaman_nlp import Planner

    planner = Planner(proto, "complete")
    sol = planner.solve()
    iterations, w = [], [0.3, 0.3, 0.4]
    for _ in range(3):
        w = [w[0] + 0.02, w[1] - 0.02, w[2]]
        sol = planner.solve(
            proto.replace({"objective.weights": w}), guess=(sol.control_points, sol.travel_time)
        )
        assert sol.ok
        iterations.append(sol.solver.iterations)
    assert sum(iterations) <= 20, iterations
