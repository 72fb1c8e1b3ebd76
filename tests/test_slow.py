"""Longer checks, deselected by default: ``python -m pytest -q -m slow``."""

from __future__ import annotations

import pytest
from helpers import PROBLEMS

from capaman_nlp import load_problem, sensitivity, solve
from capaman_nlp.apps.paper import CASES
from capaman_nlp.planning import Planner

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name,model", CASES)
def test_paper_cases_ga_defaults(name, model):
    """GAOT's defaults on the paper's problems: a feasible individual, and IPOPT from it lower."""
    sol = solve(load_problem(PROBLEMS / f"{name}.yaml"), model, start="ga", rng_seed=7)
    ga = next(s for s in sol.stages if s.stage == "ga")
    assert sol.ok and ga.status == "feasible"
    assert sol.optimal.f < ga.f < 1.0
    assert sol.solver.iterations <= 150


def test_every_default_sensitivity_against_resolves(proto):
    """Every number of the prototype problem, central differences of re-solves (one-sided
    where a side is invalid, e.g. the plate inertia at its triangle-inequality edge).
    """
    problem = proto.replace({"limits.time": [0.1, 0.25]})
    sol, sens = sensitivity(problem, "complete", start="initial", metrics=False)
    problem = sol.problem  # with the references held fixed
    planner = Planner(problem, "complete")

    def f_at(key, v):
        return planner.solve(
            problem.replace({key: v}), guess=(sol.control_points, sol.travel_time)
        ).optimal.f

    for s in sens:
        h = 1e-3 * max(abs(s.value), 1e-2)
        try:
            fd = (f_at(s.key, s.value + h) - f_at(s.key, s.value - h)) / (2 * h)
        except Exception:
            try:
                fd = (f_at(s.key, s.value + h) - sol.optimal.f) / h
            except Exception:
                fd = (sol.optimal.f - f_at(s.key, s.value - h)) / h
        scale = max(abs(fd), 1e-3 * abs(sol.optimal.f) / max(abs(s.value), 1e-2))
        assert abs(s.df_dp - fd) <= 2e-2 * scale + 1e-7, (s.key, s.df_dp, fd)
