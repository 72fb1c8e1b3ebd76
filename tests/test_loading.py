"""Reading a result folder back: a tampered or broken solution.json is refused with one
line naming the key, and a saved plan reads back exactly.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import PROTO, cli, one_line_error

from capaman_nlp.reports.digest import content_digest


# ------------------------------------------------------------------- tampered plans
@pytest.fixture(scope="module")
def saved_plan(tmp_path_factory):
    from capaman_nlp import load_problem, save_solution, solve

    out = tmp_path_factory.mktemp("plan") / "run"
    save_solution(solve(load_problem(PROTO), "complete", start="initial"), out, plots=False)
    return out


def _tamper(saved_plan: Path, tmp_path: Path, edit) -> Path:
    import json
    import shutil

    target = tmp_path / "run"
    shutil.copytree(saved_plan, target)
    data = json.loads((target / "solution.json").read_text())
    edit(data)
    (target / "solution.json").write_text(json.dumps(data) if data is not None else "{not json")
    return target


TAMPERED = {
    "not_json": (lambda d: d.clear() or d.update({"x": None}), "missing required key"),
    "no_problem": (lambda d: d.pop("problem"), "problem"),
    "problem_bad_mass": (
        lambda d: d["problem"]["masses"].update(platform=-1),
        "problem.masses.platform",
    ),
    "model_unknown": (lambda d: d.update(model="rigid"), "model"),
    "status_unknown": (lambda d: d.update(status="great"), "status"),
    "cp_short": (lambda d: d["control_points_rad"][0].pop(), "control_points_rad"),
    "cp_string": (lambda d: d["control_points_rad"][1].__setitem__(2, "x"), "control_points_rad"),
    "cp_null": (lambda d: d["control_points_rad"][1].__setitem__(2, None), "control_points_rad"),
    "tt_negative": (lambda d: d.update(travel_time=-0.3), "travel_time"),
    "tt_huge": (lambda d: d.update(travel_time=1e9), "travel_time"),
    "tt_string": (lambda d: d.update(travel_time="fast"), "travel_time"),
    "degree_wrong": (lambda d: d.update(degree=5), "degree"),
    "solver_name": (lambda d: d["solver"].update(name="magic"), "solver.name"),
    "verification_extra": (lambda d: d["verification"].update(colour=1), "verification.colour"),
    "verification_missing": (
        lambda d: d["verification"].pop("alpha_rad"),
        "verification.alpha_rad",
    ),
    "active_not_list": (lambda d: d.update(active_constraints=5), "active_constraints"),
    "metrics_string": (lambda d: d["optimal"].update(f="low"), "optimal.f"),
    "edited_cp": (
        lambda d: d["control_points_rad"][0].__setitem__(3, d["control_points_rad"][0][3] + 0.01),
        "digest",
    ),
    # a plan written with a failed status (its digest recomputed: not an edit)
    "failed_status": (
        lambda d: d.update(
            status="failed", ok=False, digest=content_digest({**d, "status": "failed", "ok": False})
        ),
        "--force",
    ),
}


@pytest.mark.parametrize("case", sorted(TAMPERED))
def test_tampered_solutions_are_refused_by_replay(saved_plan, tmp_path, case):
    edit, word = TAMPERED[case]
    target = _tamper(saved_plan, tmp_path, edit)
    r = cli("replay", str(target), timeout=120)
    one_line_error(r, word)
    assert not (target / "replay").exists()


def test_load_solution_round_trip(saved_plan):
    import json

    from capaman_nlp.reports.loading import load_solution
    from capaman_nlp.reports.output import dump_json
    from capaman_nlp.reports.solution_files import solution_dict

    again = json.loads(dump_json(solution_dict(load_solution(saved_plan))))
    assert again == json.loads((saved_plan / "solution.json").read_text())
