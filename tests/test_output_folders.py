"""Result folders are replaced only when they hold nothing but what this program wrote.

Every result folder carries a manifest (``.capaman-manifest.json``); a folder without one,
with anything it does not list, with a symbolic link in it, or of another kind, is refused
(exit 2, nothing touched). Most cases use :func:`atomic_dir` with tiny content; a few run a
cheap solve (initial start, no figures) or a two-point sweep in-process.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from helpers import PROBLEMS, ROOT, cli, one_line_error, result_folder

from capaman_nlp.cli import main
from capaman_nlp.exceptions import OutputError
from capaman_nlp.reports import safety
from capaman_nlp.reports.output import atomic_dir
from capaman_nlp.reports.safety import MANIFEST, MARKERS, check_target, clean_stale

PROTO = str(PROBLEMS / "capaman_prototype.yaml")
SOLVE = ["solve", "--problem", PROTO, "--start", "initial", "--no-plots", "--quiet"]
DEAD = 2**22 + 12345  # above the default pid_max: never a live process


def snapshot(folder: Path) -> dict[str, object]:
    """Every entry under ``folder``: a file's bytes, a link's target, a folder's mark."""
    out: dict[str, object] = {}
    for base, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(base) / name
            rel = str(p.relative_to(folder))
            out[rel] = (
                ("link", os.readlink(p))
                if p.is_symlink()
                else "dir"
                if p.is_dir()
                else p.read_bytes()
            )
    return out


def refused(target: Path, marker: str = "solution.json", *words: str) -> str:
    """Assert ``atomic_dir`` refuses ``target`` before its block, naming --out and the path."""
    ran = False
    with pytest.raises(OutputError) as err:
        with atomic_dir(target, marker) as tmp:
            ran = True
            (tmp / marker).write_text("new")
    assert not ran, "the block ran: the refusal came too late"
    text = str(err.value)
    assert err.value.key == "--out" and str(target) in text, text
    for w in words:
        assert w in text, text
    return text


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


# -------------------------------------------------------------- what is refused
def test_a_users_folder_with_a_solution_json_is_refused_and_untouched(tmp_path, capsys):
    mine = tmp_path / "mine"
    (mine / "data").mkdir(parents=True)
    (mine / "solution.json").write_text('{"mine": true}\n')
    (mine / "notes.txt").write_text("precious\n")
    (mine / "data" / "x.csv").write_text("1,2\n")
    before = snapshot(tmp_path)
    assert main([*SOLVE, "--out", str(mine)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1
        and "--out" in err[0]
        and str(mine) in err[0]
        and f"has no {MANIFEST}" in err[0]
    ), err
    refused(mine, "solution.json", f"has no {MANIFEST}")
    assert snapshot(tmp_path) == before


def test_a_solution_json_that_is_a_symlink_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_text("keep me\n")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "solution.json").symlink_to(elsewhere)
    before = snapshot(tmp_path)
    refused(mine)
    # a genuine result whose solution.json was swapped for a link: refused for the link
    run = result_folder(tmp_path / "run")
    (run / "solution.json").unlink()
    (run / "solution.json").symlink_to(elsewhere)
    before = snapshot(tmp_path)
    refused(run, "solution.json", "symbolic link", "solution.json")
    assert snapshot(tmp_path) == before and elsewhere.read_text() == "keep me\n"


def test_a_result_folder_given_through_a_symlink_is_refused(tmp_path):
    run = result_folder(tmp_path / "run")
    link = tmp_path / "link"
    link.symlink_to(run, target_is_directory=True)
    before = snapshot(tmp_path)
    refused(link, "solution.json", "symbolic link")
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    refused(dangling, "solution.json", "symbolic link")
    assert not (tmp_path / "nowhere").exists()
    assert snapshot(tmp_path) == {**before, "dangling": ("link", str(tmp_path / "nowhere"))}


def test_an_unexpected_file_in_a_genuine_result_is_refused_by_name(tmp_path, capsys):
    run = result_folder(tmp_path / "run", files={"summary.md": "ours\n", "points/00000.json": "{}"})
    (run / "my notes.txt").write_text("mine\n")
    text = refused(run, "solution.json", "1 entry", "'my notes.txt'")
    assert "summary.md" not in text
    for k in range(4):
        (run / "points" / f"mine{k}.json").write_text("{}")
    (run / "extra").mkdir()
    before = snapshot(tmp_path)
    text = refused(run, "solution.json", "6 entries", "'extra/'", "'my notes.txt'", "and 3 more")
    assert len(text) < 400, text
    assert main([*SOLVE, "--out", str(run)]) == 2 and "my notes.txt" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_a_listed_file_replaced_by_a_folder_of_yours_is_refused(tmp_path):
    run = result_folder(tmp_path / "run", files={"summary.md": "ours\n"})
    (run / "summary.md").unlink()
    (run / "summary.md").mkdir()
    (run / "summary.md" / "mine.txt").write_text("mine\n")
    refused(run, "solution.json", "'summary.md/'")
    assert (run / "summary.md" / "mine.txt").read_text() == "mine\n"


def test_a_symlink_inside_a_result_is_refused(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "big.dat").write_text("data\n")
    run = result_folder(tmp_path / "run", files={"points/00000.json": "{}"})
    (run / "points" / "00001.json").symlink_to(outside, target_is_directory=True)
    before = snapshot(tmp_path)
    refused(run, "solution.json", "symbolic link", "points/00001.json")
    assert snapshot(tmp_path) == before


def test_a_result_of_another_kind_is_refused(tmp_path):
    sweep = result_folder(
        tmp_path / "sw", "table.csv", files={"solution.json": "{}"}
    )  # holds both markers
    before = snapshot(tmp_path)
    refused(sweep, "solution.json", "another kind", "table.csv")
    with pytest.raises(OutputError, match="another kind"):
        check_target(sweep, MARKERS["paper"])
    assert check_target(sweep, MARKERS["sweep"]) == sweep.resolve()
    assert snapshot(tmp_path) == before


def write_manifest_as(run: Path, content: bytes | str) -> None:
    m = run / MANIFEST
    m.unlink()
    m.write_bytes(content if isinstance(content, bytes) else content.encode())


GOOD = {
    "format": "capaman-result-manifest",
    "version": 1,
    "marker": "solution.json",
    "files": ["solution.json"],
    "folders": [],
}
CORRUPT = {
    "not_json": "{",
    "empty": "",
    "not_utf8": b"\xff\xfe{}",
    "a_list": "[]",
    "too_deep": "[" * 100_000 + "]" * 100_000,
    "no_format": json.dumps({k: v for k, v in GOOD.items() if k != "format"}),
    "files_a_string": json.dumps({**GOOD, "files": "solution.json"}),
    "a_path_not_a_string": json.dumps({**GOOD, "files": ["solution.json", 3]}),
    "marker_a_number": json.dumps({**GOOD, "marker": 1}),
    "marker_unknown": json.dumps({**GOOD, "marker": "notes.txt"}),
}


@pytest.mark.parametrize("case", sorted(CORRUPT))
def test_a_corrupt_manifest_is_refused_cleanly(tmp_path, capsys, case):
    run = result_folder(tmp_path / "run")
    write_manifest_as(run, CORRUPT[case])
    before = snapshot(tmp_path)
    refused(
        run,
        "solution.json",
        "another kind" if case == "marker_unknown" else f"{MANIFEST} is not a valid manifest",
    )
    assert main([*SOLVE, "--out", str(run)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert snapshot(tmp_path) == before


def test_a_huge_or_special_manifest_is_refused_without_reading_it(tmp_path, monkeypatch):
    run = result_folder(tmp_path / "run")
    size = (run / MANIFEST).stat().st_size
    monkeypatch.setattr(safety, "MANIFEST_LIMIT", size - 1)
    refused(run, "solution.json", "too long")
    monkeypatch.undo()
    check_target(run, "solution.json")
    (run / MANIFEST).unlink()
    os.mkfifo(run / MANIFEST)  # reading it would block forever
    refused(run, "solution.json", "not a plain file")
    (run / MANIFEST).unlink()
    (run / MANIFEST).symlink_to(tmp_path / "elsewhere.json")
    (tmp_path / "elsewhere.json").write_text(json.dumps(GOOD))
    refused(run, "solution.json", "not a plain file")


def test_the_sweep_journal_is_not_a_result_folder(tmp_path):
    journal = tmp_path / "o.partial"
    (journal / "points").mkdir(parents=True)
    (journal / "study.json").write_text('{"hash": "x"}')
    (journal / "table.csv").write_text("a\n")
    before = snapshot(tmp_path)
    refused(journal, "table.csv", f"has no {MANIFEST}")
    assert snapshot(tmp_path) == before


def test_something_put_in_the_folder_while_the_block_runs_is_not_lost(tmp_path):
    run = result_folder(tmp_path / "run")
    with pytest.raises(OutputError, match="late.txt"):
        with atomic_dir(run, "solution.json") as tmp:
            (tmp / "solution.json").write_text("new")
            (run / "late.txt").write_text("written meanwhile\n")
    assert (run / "late.txt").read_text() == "written meanwhile\n"
    assert (run / "solution.json").read_text() == "{}\n" and leftovers(tmp_path) == []


def test_a_writer_never_leaves_a_symlink_in_a_result(tmp_path):
    with pytest.raises(RuntimeError, match="only files and folders"):
        with atomic_dir(tmp_path / "run", "solution.json") as tmp:
            (tmp / "solution.json").write_text("{}")
            (tmp / "link").symlink_to(tmp_path)
    assert list(tmp_path.iterdir()) == []


# -------------------------------------------------------------- what is replaced
def test_a_rerun_replaces_its_own_folder_with_no_mix_of_files(tmp_path):
    run = result_folder(
        tmp_path / "run",
        files={"old.txt": "1", "points/00000.json": "old", "points/00001.json": "old"},
    )
    manifest = json.loads((run / MANIFEST).read_text())
    assert manifest["marker"] == "solution.json" and manifest["kind"] == "solve"
    assert manifest["files"] == [
        "old.txt",
        "points/00000.json",
        "points/00001.json",
        "solution.json",
    ]
    assert manifest["folders"] == ["points"] and manifest["program"].startswith("capaman_nlp")
    result_folder(run, files={"new.txt": "2", "points/00000.json": "new"})
    assert sorted(snapshot(run)) == sorted(
        [MANIFEST, "new.txt", "points", "points/00000.json", "solution.json"]
    )
    assert (run / "points" / "00000.json").read_text() == "new"
    assert json.loads((run / MANIFEST).read_text())["files"] == [
        "new.txt",
        "points/00000.json",
        "solution.json",
    ]
    assert leftovers(tmp_path) == []


def test_a_solve_reruns_into_its_folder_and_its_replay_or_export(tmp_path, capsys):
    run = tmp_path / "run"
    assert main([*SOLVE, "--out", str(run)]) == 0
    first = json.loads((run / MANIFEST).read_text())
    assert set(first["files"]) == {"solution.json", "summary.md", "trajectory.csv"}
    assert (
        main(["export", str(run)]) == 0 and (run / "export-joint-trajectory" / MANIFEST).is_file()
    )
    assert check_target(run / "export-joint-trajectory", MARKERS["export"], reading=run)
    assert main([*SOLVE, "--out", str(run)]) == 0, capsys.readouterr().err  # its export is its own
    assert sorted(snapshot(run)) == sorted([MANIFEST, *first["files"]])
    assert leftovers(tmp_path) == []


def test_a_sweep_reruns_into_its_folder_with_its_points(tmp_path):
    from capaman_nlp import load_problem, sweep

    study = {
        "name": "s",
        "problem": load_problem("capaman_prototype"),
        "model": "simplified",
        "vary": {"masses.payload": [0.0, 0.5]},
    }
    out = tmp_path / "o"
    sweep(study, out=out, plots=False)
    listed = json.loads((out / MANIFEST).read_text())
    assert {"points/00000.json", "points/00001.json", "table.csv"} <= set(listed["files"])
    assert "points" in listed["folders"] and listed["kind"] == "sweep"
    (out / "mine.txt").write_text("mine\n")
    with pytest.raises(OutputError, match="mine.txt"):
        sweep(study, out=out, plots=False)
    assert (out / "mine.txt").exists() and not (tmp_path / "o.partial").exists()
    (out / "mine.txt").unlink()
    sweep(study, out=out, plots=False)  # the points are taken from the finished run
    assert json.loads((out / MANIFEST).read_text())["files"] == listed["files"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_a_result_moved_aside_by_a_dead_writer_is_restored_and_replaceable(tmp_path):
    run = result_folder(tmp_path / "run", files={"a.txt": "old"})
    aside = tmp_path / f".run.old-{DEAD}-abc"
    aside.mkdir()
    os.rename(run, aside / "d")
    (tmp_path / f".run.tmp-{DEAD}-xyz").mkdir()
    clean_stale(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert check_target(run, "solution.json") == run.resolve()  # its manifest came back with it
    os.rename(run, aside.parent / "keep")
    aside.mkdir()
    os.rename(aside.parent / "keep", aside / "d")
    result_folder(run, files={"b.txt": "new"})  # atomic_dir restores it, then replaces it
    assert sorted(snapshot(run)) == sorted([MANIFEST, "b.txt", "solution.json"])
    assert leftovers(tmp_path) == []


def test_leftovers_of_dead_writers_inside_are_tolerated_but_not_of_live_ones(tmp_path):
    run = result_folder(tmp_path / "run")
    (run / f".replay.tmp-{DEAD}-abc").mkdir()
    (run / f".replay.tmp-{DEAD}-abc" / "replay.json").write_text("{")
    assert check_target(run, "solution.json") == run.resolve()
    live = run / f".replay.tmp-{os.getpid()}-abc"
    live.mkdir()
    refused(run, "solution.json", live.name)
    live.rmdir()
    (run / f".replay.tmp-{DEAD}-abc" / "link").symlink_to(tmp_path)
    refused(run, "solution.json", f".replay.tmp-{DEAD}-abc/")


def test_a_nested_folder_counts_only_if_it_is_a_result_itself(tmp_path):
    run = result_folder(tmp_path / "run")
    result_folder(run / "replay", "replay.json")
    assert check_target(run, "solution.json") == run.resolve()
    (run / "replay" / "mine.txt").write_text("mine\n")
    refused(run, "solution.json", "'replay/'")
    (run / "replay" / "mine.txt").unlink()
    (run / "replay" / MANIFEST).unlink()
    refused(run, "solution.json", "'replay/'")


@pytest.mark.parametrize("folder, kind", [("paper", "paper"), ("motors_energy", "sweep")])
def test_the_committed_results_may_be_regenerated_in_place(folder, kind):
    path = ROOT / "results" / folder
    assert check_target(path, MARKERS[kind]) == path.resolve()
    assert json.loads((path / MANIFEST).read_text())["kind"] == kind


# ----------------------------------------------------------------- output folders
@pytest.fixture()
def clone(tmp_path):
    """A stand-in for a user's git clone: sources, a .git folder, uncommitted work."""
    root = tmp_path / "clone"
    (root / ".git").mkdir(parents=True)
    (root / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (root / "src.py").write_text("print('mine')\n")
    (root / "notes").mkdir()
    (root / "notes" / "todo.txt").write_text("uncommitted\n")
    return root


@pytest.mark.parametrize(
    "command",
    [
        ["solve", "--problem", PROTO, "--start", "initial", "--no-plots"],
        ["sensitivity", "--problem", PROTO, "--start", "initial"],
        ["paper"],
    ],
)
def test_out_refuses_the_current_directory_inside_a_clone(clone, command):
    before = snapshot(clone)
    r = cli(*command, "--out", ".", cwd=clone)
    one_line_error(r, "--out", "current directory")
    assert snapshot(clone) == before


@pytest.mark.parametrize("target", ["file", "clone", "folder", "parent"])
def test_out_refuses_what_is_not_a_result_folder(tmp_path, clone, target):
    victim = {
        "file": tmp_path / "some_file.txt",
        "clone": clone,
        "folder": clone / "notes",
        "parent": tmp_path,
    }[target]
    if target == "file":
        victim.write_text("precious\n")
    before = snapshot(tmp_path)
    r = cli(
        "solve",
        "--problem",
        PROTO,
        "--start",
        "initial",
        "--no-plots",
        "--out",
        str(victim),
        cwd=clone / "notes" if target == "parent" else ROOT,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and "--out" in r.stderr
    assert snapshot(tmp_path) == before


def test_out_refuses_root_home_and_unwritable_places(tmp_path):
    env = dict(os.environ, HOME=str(tmp_path))
    for target, word in (
        ("/", "root"),
        (str(tmp_path), "home"),
        ("/proc/capaman_out", "cannot be written"),
    ):
        t = time.perf_counter()
        r = cli(
            "solve",
            "--problem",
            PROTO,
            "--start",
            "initial",
            "--no-plots",
            "--out",
            target,
            env=env,
        )
        one_line_error(r, word)
        assert time.perf_counter() - t < 20  # refused before any solving


def test_replay_may_not_overwrite_the_result_it_reads(tmp_path):
    result = tmp_path / "run"
    r = cli("solve", "--problem", PROTO, "--start", "initial", "--no-plots", "--out", str(result))
    assert r.returncode == 0, r.stderr
    before = snapshot(result)
    r = cli("replay", str(result), "--out", str(result))
    one_line_error(r, "--out")
    r = cli("replay", str(result / "replay" / ".."), "--out", str(tmp_path))
    assert r.returncode == 2
    assert snapshot(result) == before


@pytest.mark.parametrize("name", ["..", "../../x", ".hidden", "a/b", " padded"])
def test_names_with_paths_are_refused(tmp_path, name):
    text = Path(PROTO).read_text().replace("name: capaman_prototype", f"name: '{name}'")
    path = tmp_path / "p.yaml"
    path.write_text(text)
    before = snapshot(tmp_path)
    r = cli("solve", "--problem", str(path), "--start", "initial", "--no-plots", cwd=tmp_path)
    one_line_error(r, "name")
    assert snapshot(tmp_path) == before and not (tmp_path / "results").exists()


def test_study_names_with_paths_are_refused(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text(f"name: ../escape\nproblem: {PROTO}\nvary:\n  masses.payload: [0.0]\n")
    r = cli("sweep", str(study), cwd=tmp_path)
    one_line_error(r, "study.name")
    assert (
        not (tmp_path / "escape").exists() and not (tmp_path / "results").exists()
    )  # results/../escape


def test_replacing_a_previous_result_is_allowed_and_atomic(tmp_path):
    target = tmp_path / "run"
    for k in range(2):
        with atomic_dir(target, "solution.json") as tmp:
            (tmp / "solution.json").write_text(str(k))
    assert (target / "solution.json").read_text() == "1"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit, OSError])
def test_an_interrupted_write_leaves_the_old_result_and_no_temp_folder(tmp_path, exc):
    target = tmp_path / "run"
    with atomic_dir(target, "solution.json") as tmp:
        (tmp / "solution.json").write_text("old")
    with pytest.raises(exc):
        with atomic_dir(target, "solution.json") as tmp:
            (tmp / "solution.json").write_text("new")
            raise exc()
    assert (target / "solution.json").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_stale_temp_folders_of_dead_writers_are_cleaned_and_a_moved_result_restored(tmp_path):
    dead = 2**22 + 12345  # above the default pid_max: never a live process
    (tmp_path / f".run.tmp-{dead}-abc").mkdir()
    (tmp_path / f".run.tmp-{dead}-abc" / "half.json").write_text("{")
    moved = tmp_path / f".other.old-{dead}-xyz" / "d"
    moved.mkdir(parents=True)
    (moved / "solution.json").write_text("previous")
    live = tmp_path / f".busy.tmp-{os.getpid()}-q"
    live.mkdir()
    clean_stale(tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f".busy.tmp-{os.getpid()}-q", "other"]
    assert (tmp_path / "other" / "solution.json").read_text() == "previous"


def test_check_target_is_an_api_guard_too(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "x.csv").write_text("1\n")
    with pytest.raises(OutputError) as err:
        with atomic_dir(tmp_path / "data", "solution.json"):
            pass
    assert err.value.key == "--out" and (tmp_path / "data" / "x.csv").exists()
    assert (
        check_target(tmp_path / "new" / "deeper", "solution.json")
        == (tmp_path / "new" / "deeper").resolve()
    )
