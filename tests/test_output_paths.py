"""Output safety seen from where people stand: inside a subfolder of a result folder
(``--out ..``, ``--out ../..``, ``--out .``), and with ``--out`` holding the result being
read (an export or replay into a folder that contains its source, directly or deeper).

Every target here is otherwise a folder the command may replace (a result of its own
kind, holding only what runs wrote there or result folders of their own), so each
refusal is the one rule under test: exit 2, one line naming ``--out``, nothing touched.
In-process (``capaman_nlp.cli.main``) with the working directory set by ``monkeypatch``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from helpers import result_folder

from capaman_nlp import load_problem, save_solution, solve
from capaman_nlp.cli import main
from capaman_nlp.exceptions import OutputError
from capaman_nlp.reports.export import export_result
from capaman_nlp.reports.output import atomic_dir
from capaman_nlp.reports.safety import MARKERS, check_target

PROTO = str(Path(__file__).resolve().parents[1] / "problems" / "capaman_prototype.yaml")
SOLVE = ["solve", "--problem", PROTO, "--start", "initial", "--no-plots", "--quiet"]


def snapshot(folder: Path) -> dict[str, object]:
    """Every entry under ``folder``: a file's bytes and time stamp, a folder's mark."""
    out: dict[str, object] = {}
    for base, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(base) / name
            out[str(p.relative_to(folder))] = (
                "dir" if p.is_dir() else (p.read_bytes(), p.stat().st_mtime_ns)
            )
    return out


def result(target: Path, kind: str, files: dict[str, str] | None = None) -> Path:
    """A genuine result folder of ``kind`` (:func:`helpers.result_folder`)."""
    return result_folder(target, MARKERS[kind], files)


@pytest.fixture(scope="module")
def master(tmp_path_factory):
    """A solve's result folder with its export inside (RUN/export/)."""
    sol = solve(load_problem("capaman_prototype"), "complete", start="initial")
    assert sol.ok
    run = save_solution(sol, tmp_path_factory.mktemp("master") / "run", plots=False)
    export_result(run, "csv", 100.0, run / "export")
    assert (run / "export" / "export.json").is_file()
    return run


@pytest.fixture()
def run(master, tmp_path):
    """A copy of the master result (manifests copied with it: still genuine)."""
    target = tmp_path / "run"
    shutil.copytree(master, target)
    assert check_target(target, MARKERS["solve"]) == target.resolve()
    return target


def refused(args: list[str], capsys, root: Path, *words: str) -> None:
    """``main(args)`` exits 2 with one line naming --out (and ``words``), touching nothing under
    ``root``.
    """
    before = snapshot(root)
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0], err
    for w in words:
        assert w in err[0], err
    assert snapshot(root) == before


# ------------------------------------------------ from inside a result folder
def test_out_dotdot_from_inside_a_result_is_refused(run, tmp_path, monkeypatch, capsys):
    """From RUN/export: ``--out ..`` is RUN, a solve result a rerun may replace, but the
    working directory is inside it.
    """
    monkeypatch.chdir(run / "export")
    refused([*SOLVE, "--out", ".."], capsys, tmp_path, "current directory or one of its parents")


def test_out_two_levels_up_from_deep_inside_a_result_is_refused(tmp_path, monkeypatch, capsys):
    deep = result(tmp_path / "r", "solve", {"a/b/note.txt": "ours\n"})
    monkeypatch.chdir(deep / "a" / "b")
    refused([*SOLVE, "--out", "../.."], capsys, tmp_path, "current directory or one of its parents")
    refused(
        [*SOLVE, "--out", str(deep)], capsys, tmp_path, "current directory or one of its parents"
    )


def test_out_dot_inside_a_result_of_the_commands_kind_is_refused(
    run, tmp_path, monkeypatch, capsys
):
    """From RUN/export, an export result: ``export .. --out .`` would replace the working
    directory (its source, RUN, is outside it).
    """
    monkeypatch.chdir(run / "export")
    refused(
        ["export", "..", "--format", "csv", "--out", ".", "--quiet"],
        capsys,
        tmp_path,
        "current directory",
    )
    refused(
        ["export", str(run), "--out", str(run / "export"), "--quiet"],
        capsys,
        tmp_path,
        "current directory",
    )


def test_replay_out_dot_inside_its_replay_folder_is_refused(run, tmp_path, monkeypatch, capsys):
    result(run / "replay", "replay")
    monkeypatch.chdir(run / "replay")
    refused(["replay", "..", "--out", ".", "--quiet"], capsys, tmp_path, "current directory")


def test_the_same_targets_from_outside_are_accepted(run, tmp_path, monkeypatch, capsys):
    """The rules above refuse the place of the working directory, not the targets."""
    monkeypatch.chdir(tmp_path)
    assert main(["export", "run", "--format", "csv", "--out", "run/export", "--quiet"]) == 0
    assert (run / "export" / "trajectory.csv").is_file()


# ---------------------------------------------- --out holding the result read
@pytest.fixture()
def holder(master, tmp_path):
    """An export result HOLDER with a solve result inside, HOLDER/sub/run (and HOLDER/run):
    result folders of their own, so HOLDER itself may be replaced by an export.
    """
    h = result(tmp_path / "holder", "export", {"sub/keep.txt": "ours\n"})
    shutil.copytree(master, h / "run")
    shutil.copytree(master, h / "sub" / "run")
    assert check_target(h, MARKERS["export"]) == h.resolve()
    return h


@pytest.mark.parametrize("source", ["run", "sub/run"], ids=["parent", "grandparent"])
def test_export_into_a_folder_holding_its_source_is_refused(
    holder, tmp_path, monkeypatch, capsys, source
):
    monkeypatch.chdir(tmp_path)
    src = f"holder/{source}"  # relative paths, as typed
    refused(
        ["export", src, "--format", "csv", "--out", "holder", "--quiet"],
        capsys,
        tmp_path,
        "would replace the result being read",
    )
    refused(
        ["export", str(holder / source), "--out", str(holder), "--quiet"],
        capsys,
        tmp_path,
        "would replace the result being read",
    )
    before = snapshot(tmp_path)
    with pytest.raises(OutputError) as err:  # the library's own guard, without the CLI
        export_result(Path(src), "csv", 100.0, Path("holder"))
    assert err.value.key == "--out" and "result being read" in str(err.value)
    assert snapshot(tmp_path) == before


def test_the_refusal_comes_before_any_work(holder, monkeypatch):
    """The library's guard refuses before the export is sampled and written (the check
    just before the final rename is a second line of defence, not the first).
    """
    import capaman_nlp.reports.export as export_module

    def never(*args, **kwargs):
        raise AssertionError("the export was written before the refusal")

    monkeypatch.setattr(export_module, "trajectory_csv", never)
    with pytest.raises(OutputError, match="result being read"):
        export_result(holder / "sub" / "run", "csv", 100.0, holder)
    ran = False
    with pytest.raises(OutputError, match="result being read"):
        with atomic_dir(holder, MARKERS["export"], reading=holder / "run"):
            ran = True
    assert not ran


def test_replay_into_a_folder_holding_its_source_is_refused(master, tmp_path, monkeypatch, capsys):
    h = result(tmp_path / "holder", "replay", {"sub/keep.txt": "ours\n"})
    shutil.copytree(master, h / "sub" / "run")
    assert check_target(h, MARKERS["replay"]) == h.resolve()
    monkeypatch.chdir(tmp_path)
    refused(
        ["replay", "holder/sub/run", "--out", "holder", "--quiet"],
        capsys,
        tmp_path,
        "would replace the result being read",
    )
    refused(
        ["replay", str(h / "sub" / "run"), "--out", str(h / "sub"), "--quiet"],
        capsys,
        tmp_path,
        "--out",
    )


def test_export_onto_its_own_source_is_refused(run, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    refused(["export", "run", "--out", "run", "--quiet"], capsys, tmp_path, "--out")
    with pytest.raises(OutputError):
        export_result(run, "csv", 100.0, run)
