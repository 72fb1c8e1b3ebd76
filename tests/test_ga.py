"""The GA: determinism, bounds, feasibility on the paper problems, GA + IPOPT, and a
multi-modal test function where the GA seed finds the global minimum.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from helpers import ROOT, cli

from capaman_nlp import GASettings, ProblemError, solve
from capaman_nlp.planning.ga import GeneticAlgorithm, _better_than, rank_order
from capaman_nlp.planning.seeding import CapamanGA, distinct_starts, run_ga
from capaman_nlp.reports.solution_files import solution_dict
from capaman_nlp.transcription import build_nlp

SMALL = GASettings(population=40, generations=25)


@pytest.fixture(scope="module")
def proto_nlp(proto):
    return build_nlp(proto, "complete", hessian="limited-memory")


def test_same_seed_same_result_other_seed_other_result(proto_nlp, proto):
    _, a = run_ga(proto_nlp, proto, SMALL, seed=3)
    _, b = run_ga(proto_nlp, proto, SMALL, seed=3)
    _, c = run_ga(proto_nlp, proto, SMALL, seed=4)
    np.testing.assert_array_equal(a.population, b.population)
    assert a.history == b.history and a.f == b.f
    assert not np.array_equal(a.best, c.best)


def test_population_stays_within_bounds(proto_nlp, proto):
    adapter, res = run_ga(proto_nlp, proto, SMALL, seed=1)
    assert np.all(res.population >= adapter.lower) and np.all(res.population <= adapter.upper)
    assert res.evaluations == SMALL.population + SMALL.generations * 30


def test_ga_objective_is_the_nlps_f(proto_nlp, proto):
    adapter = CapamanGA(proto_nlp)
    f, v = adapter.evaluate(adapter.z0[None, :])
    assert f[0] == pytest.approx(1.0, abs=1e-15) and v[0] == 0.0
    # at any individual, GA's f = the NLP objective with the split at its tight values
    z = adapter.z0.copy()
    z[:-1] += 0.02
    cp, Tt = adapter.to_guess(z)
    x = proto_nlp.pack(cp, Tt)
    assert adapter.evaluate(z[None, :])[0][0] == pytest.approx(
        float(proto_nlp.funcs["metrics"](x, proto_nlp.p0)[0]), rel=1e-12
    )


@pytest.mark.parametrize("name", ["proto", "robust"])
def test_random_population_finds_a_feasible_plan(name, request):
    """Without the initial trajectory in the population: all individuals random."""
    paper = {
        "trajectory.boundary": "velocity",
        "trajectory.control_points": 8,
    }  # the paper's formulation
    problem = request.getfixturevalue(name).replace(paper)
    nlp = build_nlp(problem, "complete", hessian="limited-memory")
    adapter = CapamanGA(nlp)
    res = GeneticAlgorithm(GASettings(population=60, generations=40)).run(
        adapter, np.random.default_rng(0)
    )
    assert res.feasible and res.f < 1.0
    assert (
        res.history["feasible_share"][-1] > res.history["feasible_share"][0]
        or res.history["feasible_share"][0] == 1
    )


def test_ranking_is_feasibility_first():
    f = np.array([0.5, 0.1, 0.9, np.nan, 0.3])
    v = np.array([0.0, 2.0, 0.0, np.inf, 0.5])
    assert rank_order(f, v).tolist() == [0, 2, 4, 1, 3]


def test_ga_plus_ipopt_is_never_worse(proto):
    ga_alone = solve(proto, "simplified", solver="ga", ga=SMALL, rng_seed=2)
    both = solve(proto, "simplified", start="ga", ga=SMALL, rng_seed=2)
    assert ga_alone.ok and both.ok
    assert ga_alone.solver.name == "ga" and ga_alone.status == "feasible"
    assert both.optimal.f < ga_alone.optimal.f
    assert [s.stage for s in both.stages] == ["ga", "ipopt"]
    assert both.stages[0].f == pytest.approx(ga_alone.optimal.f, rel=1e-12)


@pytest.mark.slow
def test_multistart_lists_every_start(proto):
    s = solve(proto, "simplified", start="multistart", starts=3, ga=SMALL, rng_seed=1)
    assert s.ok and len(s.multistart) == 3
    assert s.optimal.f == pytest.approx(min(r.f for r in s.multistart), rel=1e-9)
    assert "multistart" in solution_dict(s)


class Rastrigin:
    """f(z) = 10 d + sum(z^2 - 10 cos(2 pi z)) on [-5.12, 5.12]^d: global minimum 0 at 0,
    a local minimum near every integer point.
    """

    def __init__(self, d: int = 2) -> None:
        z = ca.MX.sym("z", d)
        self.f = 10 * d + ca.sum1(z**2 - 10 * ca.cos(2 * np.pi * z))
        self.z = z
        self.fun = ca.Function("f", [z], [self.f])
        self.lower, self.upper = np.full(d, -5.12), np.full(d, 5.12)

    def evaluate(self, Z):
        return np.array(self.fun(Z.T)).ravel(), np.zeros(len(Z))

    def ipopt(self, z0):
        S = ca.nlpsol(
            "s",
            "ipopt",
            {"x": self.z, "f": self.f},
            {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"},
        )
        r = S(x0=z0, lbx=self.lower, ubx=self.upper)
        return float(r["f"]), np.array(r["x"]).ravel()


def test_ga_seed_reaches_the_global_minimum_where_the_plain_start_does_not():
    prob = Rastrigin()
    z_plain = np.array([3.3, -2.2])
    f_plain, _ = prob.ipopt(z_plain)
    res = GeneticAlgorithm(GASettings(population=60, generations=60)).run(
        prob, np.random.default_rng(0)
    )
    f_seeded, z = prob.ipopt(res.best)
    assert f_plain > 1.0  # stuck in a local minimum
    assert f_seeded < 1e-8 and np.abs(z).max() < 1e-5


def test_distinct_starts_are_distinct(proto_nlp, proto):
    adapter, res = run_ga(proto_nlp, proto, SMALL, seed=0)
    zs = distinct_starts(adapter, res, 5)
    assert len(zs) == 5
    span = adapter.upper - adapter.lower
    for i in range(5):
        for j in range(i):
            assert np.max(np.abs((zs[i] - zs[j]) / span)) > 1e-3


def test_settings_are_validated():
    with pytest.raises(ProblemError) as e:
        GASettings(population=10)
    assert e.value.key == "ga.population"
    with pytest.raises(ProblemError) as e:
        GASettings(selection_q=1.5)
    assert e.value.key == "ga.selection_q"
    s = GASettings.from_strings(["selection_q=0.1", "arith=3", "elitism=no"], population=90)
    assert (s.selection_q, s.arith, s.elitism, s.population) == (0.1, 3, False, 90)
    with pytest.raises(ProblemError) as e:
        GASettings.from_strings(["mutation_rate=0.1"])
    assert e.value.key == "ga.mutation_rate"


def test_cli_bad_ga_option_exit_2(tmp_path):
    r = cli("solve", "--ga-option", "arith=two", "--out", str(tmp_path / "o"), cwd=ROOT)
    assert r.returncode == 2 and "ga.arith" in r.stderr and not (tmp_path / "o").exists()


def test_ga_plan_falls_back_to_a_verified_individual():
    """If the best individual fails the fine-grid check, the best verified one is reported."""
    from types import SimpleNamespace

    from capaman_nlp.planning.solving import _verified_ga_plan
    from capaman_nlp.records import GAInfo

    class FakePlanner:
        def as_solution(self, problem, cp, Tt, status, solver_info):
            return SimpleNamespace(ok=cp[0] >= 2, cp=cp, solver=solver_info, status=status)

    class FakeAdapter:
        def to_guess(self, z):
            return z, 0.3

    pop = np.array([[1.0], [1.5], [2.0], [3.0]])
    res = SimpleNamespace(best=pop[0], feasible=True, population=pop, pop_violation=np.zeros(4))
    info = GAInfo(name="ga", return_status="feasible", build_time_s=0.0, solve_time_s=0.0)
    sol = _verified_ga_plan(FakePlanner(), None, FakeAdapter(), res, info)
    assert sol.ok and sol.cp[0] == 2.0 and sol.solver.picked_rank == 2
    res.pop_violation = np.array([0.0, 0.0, 1.0, 1.0])  # no verified feasible one: keep the best
    sol = _verified_ga_plan(FakePlanner(), None, FakeAdapter(), res, info)
    assert not sol.ok and sol.cp[0] == 1.0


# ----------------------------------------------------------------------------- the GA


class RastriginBox:
    """f(z) = 10 d + sum(z^2 - 10 cos(2 pi z)) on [-5.12, 5.12]^d, unconstrained."""

    def __init__(self, d: int = 4) -> None:
        self.lower, self.upper = np.full(d, -5.12), np.full(d, 5.12)

    def evaluate(self, Z):
        return 10 * Z.shape[1] + np.sum(Z**2 - 10 * np.cos(2 * np.pi * Z), axis=1), np.zeros(len(Z))


class Pinhole:
    """f(z) = sum z, feasible only within 1e-9 of c (violation: the distance beyond that).

    Seeded with c, the GA keeps a feasible best only if elitism puts it back whenever
    selection or the operators lose it: nothing else is ever feasible.
    """

    c = np.array([0.3, -0.2, 0.1])

    def __init__(self) -> None:
        self.lower, self.upper = np.full(3, -1.0), np.full(3, 1.0)

    def evaluate(self, Z):
        return np.sum(Z, axis=1), np.maximum(np.abs(Z - self.c).max(axis=1) - 1e-9, 0.0)


ELITISM_RUN = {"population": 40, "generations": 30}


def _rises(history):
    return sum(b > a for a, b in zip(history, history[1:]))


def test_elitism_is_the_default():
    assert GASettings().elitism is True and GASettings(**ELITISM_RUN).elitism is True


@pytest.mark.parametrize("seed", range(4))
def test_best_so_far_never_rises_with_elitism(seed):
    res = GeneticAlgorithm(GASettings(**ELITISM_RUN)).run(
        RastriginBox(), np.random.default_rng(seed)
    )
    h = res.history["best_f"]
    assert len(h) == ELITISM_RUN["generations"] and _rises(h) == 0
    assert res.f == h[-1] == min(h) and res.pop_f[0] == res.f


def test_without_elitism_the_best_is_lost_on_the_same_problem():
    """What the test above would see with elitism off (same seed): the best rises."""
    res = GeneticAlgorithm(GASettings(**ELITISM_RUN, elitism=False)).run(
        RastriginBox(), np.random.default_rng(0)
    )
    assert _rises(res.history["best_f"]) >= 1


@pytest.mark.parametrize("seed", range(3))
def test_elitism_keeps_the_only_feasible_individual(seed):
    p = Pinhole()
    res = GeneticAlgorithm(GASettings(**ELITISM_RUN)).run(
        p, np.random.default_rng(seed), initial=p.c[None, :]
    )
    assert res.history["best_violation"] == [0.0] * ELITISM_RUN["generations"]
    assert res.history["best_f"] == [pytest.approx(0.2, abs=1e-12)] * ELITISM_RUN["generations"]
    assert res.feasible and np.array_equal(res.best, p.c)


def test_without_elitism_the_only_feasible_individual_is_lost():
    p = Pinhole()
    res = GeneticAlgorithm(GASettings(**ELITISM_RUN, elitism=False)).run(
        p, np.random.default_rng(0), initial=p.c[None, :]
    )
    assert max(res.history["best_violation"]) > 0.0


def test_feasibility_first_comparison():
    """Feasible beats infeasible whatever f; feasible ones by f, infeasible ones by
    violation; ties are not "better".
    """
    assert _better_than(10.0, 0.0, -10.0, 1e-12) and not _better_than(-10.0, 1e-12, 10.0, 0.0)
    assert _better_than(1.0, 0.0, 2.0, 0.0) and not _better_than(2.0, 0.0, 1.0, 0.0)
    assert _better_than(9.0, 0.1, 1.0, 0.2) and not _better_than(1.0, 0.2, 9.0, 0.1)
    assert not _better_than(1.0, 0.0, 1.0, 0.0) and not _better_than(1.0, 0.3, 2.0, 0.3)
    assert _better_than(1.0, -0.0, 5.0, np.inf) and not _better_than(5.0, np.inf, 1.0, 0.0)
