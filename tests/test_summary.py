"""What summary.md prints is true: its formula reproduces its f from its own printed
numbers, for every problem kind the project ships (a single move, a task with dwells, a
cycle, motors with electrical energy, minimum time).
"""

from __future__ import annotations

import re

import pytest
from helpers import PROBLEMS

from capaman_nlp import load_problem, solve
from capaman_nlp.reports.solution_files import summary_markdown

NUMBER = r"([-+0-9.eE]+)"


def printed(text: str) -> dict[str, float]:
    """f, E, Tt, J of the final row, E0, J0, T0 of the references, the weights."""
    row = next(
        ln for ln in text.splitlines() if ln.startswith("| ") and ("Optimal" in ln or "Final" in ln)
    )
    f, E, Tt, J = (float(c) for c in row.strip("|").split("|")[1:5])
    ref = next(ln for ln in text.splitlines() if ln.startswith("References:"))
    E0 = float(re.search(rf"E0 = {NUMBER} J", ref)[1])
    J0 = float(re.search(rf"J0 = {NUMBER} rad/s\^3", ref)[1])
    T0 = float(
        re.findall(rf"= {NUMBER} s", ref.split("T0 =", 1)[1])[-1]
        if "dwells" in ref
        else re.search(rf"T0 = {NUMBER} s", ref)[1]
    )
    K = [float(k) for k in re.search(r"weights K = \[([^\]]*)\]", text)[1].split(",")]
    return {"f": f, "E": E, "Tt": Tt, "J": J, "E0": E0, "J0": J0, "T0": T0, "K": K}


#: The robust problem solves on two machines: its formula is checked by CI's slow run.
HEAVY = {"pick_and_place_payloads"}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.slow) if n in HEAVY else n
        for n in sorted(p.stem for p in PROBLEMS.glob("*.yaml"))
    ],
)
def test_the_printed_formula_gives_the_printed_f(name):
    sol = solve(load_problem(PROBLEMS / f"{name}.yaml"), "complete", start="initial")
    n = printed(summary_markdown(sol))
    K = n["K"]
    f = K[0] * n["E"] / n["E0"] + K[1] * n["Tt"] / n["T0"] + K[2] * n["J"] / n["J0"]
    assert f == pytest.approx(n["f"], rel=2e-3, abs=2e-4), n  # the table prints 4 digits


def test_a_task_with_dwells_prints_the_dwells_in_T0():
    sol = solve(load_problem("pick_and_place"), "complete", start="initial")
    text = summary_markdown(sol)
    assert "T0 = 0.9 s of motion + 0.2 s of dwells = 1.1 s" in text
    assert printed(text)["T0"] == pytest.approx(1.1)


def test_a_cycle_that_flies_through_its_start_is_described_as_it_is():
    """The plan is periodic: it starts moving. The summary says so, lists no violation of a
    rest that is not required, and does not advise the boundary it already has.
    """
    p = load_problem("pick_and_place").replace({"trajectory.rest_at_start": False})
    sol = solve(p, "complete", start="initial")
    text = summary_markdown(sol)
    assert sol.verification.rest_start_rad_s > 0.01 and sol.ok
    assert "flies through its start" in text and "cannot start from rest" in text
    assert "'acceleration' makes the ends smooth" not in text
    assert "| rest at start / end [rad/s] | not required" in text
