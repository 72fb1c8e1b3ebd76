"""Exports and the trust in a result folder: the digest of solution.json, a plan that is
not ok, the status in every exported file, the bounded number of samples.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from capaman_nlp import ProblemError, load_problem, load_solution, save_solution, solve
from capaman_nlp.reports.digest import content_digest
from capaman_nlp.reports.export import MAX_SAMPLES, export_result


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    sol = solve(load_problem("capaman_prototype"), "complete", start="initial")
    assert sol.ok
    return save_solution(sol, tmp_path_factory.mktemp("plan") / "run", plots=False)


def _copy(saved, tmp_path, edit=None, redigest=False):
    target = tmp_path / "r"
    shutil.copytree(saved, target)
    d = json.loads((target / "solution.json").read_text())
    if edit is not None:
        edit(d)
    if redigest:
        d["digest"] = content_digest(d)
    (target / "solution.json").write_text(json.dumps(d))
    return target


@pytest.mark.parametrize("csv", ["kept", "deleted", "folder", "truncated"])
def test_an_edit_of_1e_5_is_refused_whatever_became_of_trajectory_csv(saved, tmp_path, csv):
    def edit(d):
        d["control_points_rad"][1][4] *= 1 + 1e-5

    target = _copy(saved, tmp_path, edit)
    if csv != "kept":
        (target / "trajectory.csv").unlink()
        if csv == "folder":
            (target / "trajectory.csv").mkdir()
        elif csv == "truncated":
            (target / "trajectory.csv").write_text("t [s]\n")
    with pytest.raises(ProblemError) as err:
        load_solution(target)
    assert err.value.key == "digest"
    with pytest.raises(ProblemError, match="digest"):
        export_result(target, "csv", 100.0, tmp_path / "exp")
    assert not (tmp_path / "exp").exists()


def test_a_missing_digest_is_refused(saved, tmp_path):
    target = _copy(saved, tmp_path, lambda d: d.pop("digest"))
    with pytest.raises(ProblemError) as err:
        load_solution(target)
    assert err.value.key == "digest"


@pytest.mark.parametrize("knots", ["zeros", "reversed"])
def test_knots_that_are_not_the_clamped_uniform_ones_are_refused(saved, tmp_path, knots):
    def edit(d):
        d["knots"] = [0.0] * len(d["knots"]) if knots == "zeros" else d["knots"][::-1]

    with pytest.raises(ProblemError) as err:
        load_solution(_copy(saved, tmp_path, edit, redigest=True))
    assert err.value.key == "knots"


def test_a_plan_that_is_not_ok_is_exported_only_with_force(saved, tmp_path):
    target = _copy(
        saved, tmp_path, lambda d: d.update(status="limit_violated", ok=False), redigest=True
    )
    with pytest.raises(ProblemError) as err:
        export_result(target, "joint-trajectory", 100.0, tmp_path / "exp")
    assert err.value.key == "status" and "--force" in str(err.value)
    assert not (tmp_path / "exp").exists()
    out = export_result(target, "joint-trajectory", 100.0, tmp_path / "exp", force=True)
    data = json.loads((out / "joint_trajectory.json").read_text())
    assert data["status"] == "limit_violated" and data["ok"] is False
    assert json.loads((out / "export.json").read_text())["status"] == "limit_violated"
    out = export_result(target, "csv", 100.0, tmp_path / "exp_csv", force=True)
    first = (out / "trajectory.csv").read_text().splitlines()[0]
    assert first.startswith("#") and "status: limit_violated" in first


def test_an_exported_csv_reads_with_its_status_line(saved, tmp_path):
    out = export_result(saved, "csv", 100.0, tmp_path / "exp")
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert "status: optimal" in lines[0] and lines[1].startswith("t [s],alpha_1 [rad]")
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=2, ndmin=2)
    assert data[-1, 0] == pytest.approx(load_solution(saved).travel_time, abs=1e-15)


def test_the_number_of_exported_samples_is_bounded(saved, tmp_path):
    Tt = load_solution(saved).travel_time
    rate = 1.01 * MAX_SAMPLES / Tt
    with pytest.raises(ProblemError) as err:
        export_result(saved, "joint-trajectory", rate, tmp_path / "exp")
    assert err.value.key == "--rate" and str(MAX_SAMPLES) in str(err.value)
    assert not (tmp_path / "exp").exists()


def test_each_format_has_its_own_folder_and_one_export_never_removes_another(saved):
    """``export R`` then ``export R --format csv`` deleted the first export."""
    from capaman_nlp.reports.export import default_folder

    first = export_result(saved, "joint-trajectory", 100.0)
    second = export_result(saved, "csv", 100.0)
    assert (
        first == default_folder(saved, "joint-trajectory") != second == default_folder(saved, "csv")
    )
    assert (first / "joint_trajectory.json").is_file() and (second / "trajectory.csv").is_file()
    assert (first / "spline.json").is_file() and (second / "spline.json").is_file()
