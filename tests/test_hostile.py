"""A careless or hostile user: output folders that are not ours, bad input, signals.

Each case asserts the exit code, a one-line message of bounded length, and that nothing
outside the target changed.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import PROBLEMS, ROOT

from capaman_nlp.exceptions import OutputError
from capaman_nlp.reports.output import atomic_dir
from capaman_nlp.reports.safety import check_target, clean_stale

PROTO = str(PROBLEMS / "capaman_prototype.yaml")


def cli(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 120):
    return subprocess.run([sys.executable, "-m", "capaman_nlp", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env, timeout=timeout)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_line_error(r, *words: str) -> None:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and len(lines[0]) < 400, r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]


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


@pytest.mark.parametrize("command", [["solve", "--problem", PROTO, "--start", "initial", "--no-plots"],
                                     ["sensitivity", "--problem", PROTO, "--start", "initial"],
                                     ["paper"]])
def test_out_refuses_the_current_directory_inside_a_clone(clone, command):
    before = snapshot(clone)
    r = cli(*command, "--out", ".", cwd=clone)
    one_line_error(r, "--out", "current directory")
    assert snapshot(clone) == before


@pytest.mark.parametrize("target", ["file", "clone", "folder", "parent"])
def test_out_refuses_what_is_not_a_result_folder(tmp_path, clone, target):
    victim = {"file": tmp_path / "some_file.txt", "clone": clone, "folder": clone / "notes",
              "parent": tmp_path}[target]
    if target == "file":
        victim.write_text("precious\n")
    before = snapshot(tmp_path)
    r = cli("solve", "--problem", PROTO, "--start", "initial", "--no-plots", "--out", str(victim),
            cwd=clone / "notes" if target == "parent" else ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "--out" in r.stderr
    assert snapshot(tmp_path) == before


def test_out_refuses_root_home_and_unwritable_places(tmp_path):
    env = dict(os.environ, HOME=str(tmp_path))
    for target, word in (("/", "root"), (str(tmp_path), "home"), ("/proc/capaman_out", "cannot be written")):
        t = time.perf_counter()
        r = cli("solve", "--problem", PROTO, "--start", "initial", "--no-plots", "--out", target, env=env)
        one_line_error(r, word)
        assert time.perf_counter() - t < 20          # refused before any solving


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
    assert sorted(p.name for p in tmp_path.parent.iterdir() if p.name == "escape") == []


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
    dead = 2 ** 22 + 12345                      # above the default pid_max: never a live process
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
    assert check_target(tmp_path / "new" / "deeper", "solution.json") == (tmp_path / "new" / "deeper").resolve()


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_signals_end_with_one_line_and_no_leftovers(tmp_path, sig, code, word):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "capaman_nlp", "solve", "--problem", PROTO, "--out", str(out),
                             "--ga-generations", "100000"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)                              # inside the GA
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and word in err and len(err.strip().splitlines()) <= 2
    assert list(tmp_path.iterdir()) == []
