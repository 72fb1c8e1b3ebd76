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

import capaman_nlp.cli as cli_module
from capaman_nlp.exceptions import OutputError, ProblemError
from capaman_nlp.reports.digest import content_digest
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
    assert not (tmp_path / "escape").exists() and not (tmp_path / "results").exists()   # results/../escape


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
    # a background job inherits SIGINT as ignored: give the child the default disposition back
    proc = subprocess.Popen([sys.executable, "-m", "capaman_nlp", "solve", "--problem", PROTO, "--out", str(out),
                             "--ga-generations", "100000", "--progress"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler))
    first = proc.stderr.readline()               # the GA's first progress line: inside the GA now
    assert first.startswith(("GA", "warning")), first
    while not first.startswith("GA"):
        first = proc.stderr.readline()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()                              # never leave a 100000-generation GA behind
        proc.communicate()
        raise
    assert proc.returncode == code, err
    tail = [ln for ln in err.strip().splitlines() if not ln.startswith("GA")]   # progress lines aside
    assert "Traceback" not in err and word in err and len(tail) <= 2, err
    assert list(tmp_path.iterdir()) == [], err


def _chained(cause: BaseException) -> None:
    try:
        raise cause
    except BaseException as exc:
        raise SystemError("<function DM.__array__> returned a result with an exception set") from exc


@pytest.mark.parametrize("cause, code, word", [(KeyboardInterrupt(), 130, "interrupted"),
                                               (cli_module._Terminated(), 143, "terminated")])
def test_a_signal_inside_a_casadi_call_is_one_line(monkeypatch, capsys, cause, code, word):
    """Ctrl-C that lands in DM.__array__ (numpy calling it from C, the GA's hot loop) comes
    out of CPython as a SystemError chained from the KeyboardInterrupt: it printed a
    traceback and exit 1 (once in a while in the signals test above). Deterministic here.
    """
    monkeypatch.setattr(cli_module, "cmd_inspect", lambda args: _chained(cause))
    assert cli_module.main(["inspect"]) == code
    err = capsys.readouterr().err
    assert err.strip() == f"{word}: nothing was written"


def test_other_system_errors_are_not_taken_for_signals(monkeypatch):
    monkeypatch.setattr(cli_module, "cmd_inspect", lambda args: _chained(ValueError("x")))
    with pytest.raises(SystemError):
        cli_module.main(["inspect"])


# ------------------------------------------------------------------ input files
def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _bomb() -> str:
    text, prev = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n', "a"
    for k in "bcdefghi":
        text += f"{k}: &{k} [" + ",".join([f"*{prev}"] * 9) + "]\n"
        prev = k
    return text


PROTO_TEXT = Path(PROTO).read_text()
HOSTILE_FILES = {
    "alias_bomb": (_bomb(), "aliases"),
    "deep_nesting": ("[" * 10000 + "]" * 10000 + "\n", "nests deeper"),
    "duplicate_limits": (PROTO_TEXT + "\nlimits:\n  alpha_deg: [[60, 90], [50, 120], [80, 100]]\n  time: [0.1, 0.5]\n",
                         "given twice"),
    "huge_list": ("name: x\ngeometry: [" + ",".join(["1"] * 200000) + "]\n", "input files are at most"),
    "huge_time": (PROTO_TEXT.replace("initial_time: 0.3", "initial_time: 1e308"), "trajectory.initial_time"),
    "time_1e4": (PROTO_TEXT.replace("initial_time: 0.3", "initial_time: 1e4"), "trajectory.initial_time"),
    "t0_outside_limits": (PROTO_TEXT.replace("initial_time: 0.3", "initial_time: 0.0001"), "trajectory.initial_time"),
    "tiny_b": (PROTO_TEXT.replace("b: 0.080", "b: 1e-300").replace("b: 0.08 ", "b: 1e-300 "), "geometry.b"),
    "negative_payload": (PROTO_TEXT.replace("bar: 0.100}", "bar: 0.100, payload: -1e-9}"), "masses.payload"),
    "many_control_points": (PROTO_TEXT.replace("control_points: 10 ", "control_points: 100000 "),
                            "trajectory.control_points"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_FILES))
@pytest.mark.parametrize("command", ["inspect", "solve"])
def test_hostile_problem_files_exit_2_quickly_with_one_short_line(tmp_path, case, command):
    text, word = HOSTILE_FILES[case]
    path = _write(tmp_path, f"{case}.yaml", text)
    t = time.perf_counter()
    args = [command, "--problem", path] + (["--out", str(tmp_path / "o"), "--no-plots"] if command == "solve" else [])
    r = cli(*args, timeout=60)
    assert time.perf_counter() - t < 20
    one_line_error(r, word)
    assert not (tmp_path / "o").exists()


def test_dev_zero_is_refused_at_once():
    t = time.perf_counter()
    r = cli("inspect", "--problem", "/dev/zero", timeout=30)
    one_line_error(r, "not a regular file")
    assert time.perf_counter() - t < 10


def test_exponent_numbers_without_a_dot_are_numbers(tmp_path):
    from capaman_nlp import load_problem
    text = PROTO_TEXT.replace("gravity: 9.81", "gravity: 981e-2")
    assert load_problem(_write(tmp_path, "e.yaml", text)).gravity == pytest.approx(9.81)


def test_error_messages_quote_at_most_200_characters_of_a_value():
    from capaman_nlp.exceptions import ProblemError
    msg = str(ProblemError("k", list(range(10 ** 6)), "bad"))
    assert len(msg) < 300 and "characters" in msg


@pytest.mark.parametrize("args, key", [
    (["--rng-seed", "-1"], "rng_seed"), (["--ga-generations", "0"], "ga.generations"),
    (["--ga-population", "1"], "ga.population"), (["--ga-option", "elitism=on2"], "ga.elitism"),
    (["--ga-option", "arith=x"], "ga.arith"), (["--starts", "0", "--start", "multistart"], "starts"),
    ([f"--ga-option={k}=0" for k in ("arith", "heuristic", "simple", "boundary", "multi_non_uniform",
                                     "non_uniform", "uniform")], "ga.arith"),
])
def test_bad_solve_options_name_their_key(tmp_path, args, key):
    r = cli("solve", "--problem", PROTO, "--out", str(tmp_path / "o"), *args)
    one_line_error(r, key)
    assert "must be a int" not in r.stderr and not (tmp_path / "o").exists()


def test_elitism_words_are_read_or_refused():
    from capaman_nlp import GASettings
    assert GASettings.from_strings(["elitism=on"]).elitism is True
    assert GASettings.from_strings(["elitism=off"]).elitism is False


# ----------------------------------------------------------------------- studies
MALFORMED_STUDIES = {
    "vary_a_list": ("vary: [1, 2]\n", "study.vary"),
    "vary_a_string": ("vary: payload\n", "study.vary"),
    "bad_value_in_list": ("vary:\n  masses.payload: [0.0, abc, 1.0]\n", "masses.payload"),
    "negative_in_list": ("vary:\n  masses.payload: [0.0, -1.0]\n", "masses.payload"),
    "range_huge": ("vary:\n  masses.payload: {range: [0, 1, 100000000]}\n", "study.vary.masses.payload"),
    "range_strings": ("vary:\n  masses.payload: {range: [a, b, 3]}\n", "study.vary.masses.payload"),
    "simplex_tiny": ("vary:\n  objective.weights: {simplex: 0.0001}\n", "study.vary.objective.weights"),
    "product_too_big": ("vary:\n  masses.payload: {range: [0, 1, 1000]}\n  masses.bar: {range: [0.1, 1, 1000]}\n",
                        "study.vary"),
    "block_zero": ("block: 0\nvary:\n  masses.payload: [0.0]\n", "study.block"),
    "model_list": ("model: [complete]\nvary:\n  masses.payload: [0.0]\n", "study.model"),
    "epsilon_not_mapping": ("mode: epsilon\nepsilon: [1, 2]\n", "study.epsilon"),
    "epsilon_negative_jerk": ("mode: epsilon\nepsilon:\n  jerk: [-5]\n", "study.epsilon.jerk"),
    "epsilon_in_weighted": ("epsilon:\n  jerk: [100]\nvary:\n  masses.payload: [0.0]\n", "study.epsilon"),
    "unknown_key": ("colour: red\nvary:\n  masses.payload: [0.0]\n", "study.colour"),
    "not_a_mapping": ("- 1\n- 2\n", "mapping"),
    "problem_missing": ("problem: nowhere.yaml\nvary:\n  masses.payload: [0.0]\n", "<file>"),
    "name_path": ("name: ../../x\nvary:\n  masses.payload: [0.0]\n", "study.name"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED_STUDIES))
def test_malformed_studies_exit_2_before_any_solve(tmp_path, case):
    body, word = MALFORMED_STUDIES[case]
    head = "" if "problem:" in body or case == "not_a_mapping" else f"problem: {PROTO}\n"
    if case != "not_a_mapping" and "model:" not in body:
        head += "model: simplified\n"
    path = _write(tmp_path, "s.yaml", head + body)
    t = time.perf_counter()
    r = cli("sweep", path, "--out", str(tmp_path / "o"), cwd=tmp_path, timeout=60)
    one_line_error(r, word)
    assert time.perf_counter() - t < 20
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.partial").exists()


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
    "problem_bad_mass": (lambda d: d["problem"]["masses"].update(platform=-1), "problem.masses.platform"),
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
    "verification_missing": (lambda d: d["verification"].pop("alpha_rad"), "verification.alpha_rad"),
    "active_not_list": (lambda d: d.update(active_constraints=5), "active_constraints"),
    "metrics_string": (lambda d: d["optimal"].update(f="low"), "optimal.f"),
    "edited_cp": (lambda d: d["control_points_rad"][0].__setitem__(3, d["control_points_rad"][0][3] + 0.01),
                  "digest"),
    # a plan written with a failed status (its digest recomputed: not an edit)
    "failed_status": (lambda d: d.update(status="failed", ok=False, digest=content_digest({**d, "status": "failed",
                                                                                           "ok": False})), "--force"),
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


# ----------------------------------------------------------------- sweep workers
def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _children_outlive_a_kill(cmd: list[str], at_least: int) -> list[int]:
    """Start ``cmd``, wait for ``at_least`` child processes, SIGKILL it; the children still
    alive (not zombies) 15 s later, killed so that a failing run leaves none behind.
    """
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 30
    while time.time() < deadline and len(_children(proc.pid)) < at_least:
        time.sleep(0.1)
    kids = _children(proc.pid)
    assert len(kids) >= at_least
    proc.kill()
    proc.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(Path(f"/proc/{k}").exists() for k in kids):
        time.sleep(0.1)
    alive = [k for k in kids if Path(f"/proc/{k}").exists()
             and "zombie" not in Path(f"/proc/{k}/status").read_text().lower()]
    for k in alive:
        os.kill(k, signal.SIGKILL)
    return alive


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_pool_workers_die_with_their_parent(tmp_path):
    study = _write(tmp_path, "s.yaml", f"problem: {PROTO}\nmodel: simplified\nblock: 1\n"
                   "vary:\n  masses.payload: {range: [0.0, 5.0, 200]}\n")
    assert _children_outlive_a_kill([sys.executable, "-m", "capaman_nlp", "sweep", study, "--workers", "2",
                                     "--out", str(tmp_path / "o"), "--quiet"], at_least=2) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_plot_worker_ends_with_a_killed_solve(tmp_path):
    """The figures' process waits for its job on a pipe: a killed parent must end it (it
    held its own copy of the parent's end, so it waited for ever).
    """
    assert _children_outlive_a_kill([sys.executable, "-m", "capaman_nlp", "solve", "--problem", str(PROTO),
                                     "--ga-generations", "2000", "--out", str(tmp_path / "o"), "--quiet"],
                                    at_least=1) == []


def test_a_dead_plot_worker_is_one_clear_error(tmp_path):
    """Killed (say, out of memory) before it drew: one RuntimeError that says so, and close()
    after it raises nothing (it used to hide the first error behind a BrokenPipeError).
    """
    from capaman_nlp.reports.figures import PlotWorker
    from capaman_nlp.reports.study_files import render_study

    worker = PlotWorker()
    if worker._proc is None:
        pytest.skip("no fork here: the figures are drawn in-process")
    os.kill(worker._proc.pid, signal.SIGKILL)
    worker._proc.join()
    with pytest.raises(RuntimeError, match="died"):
        worker.render({"study": {"name": "s", "model": "simplified"}, "rows": []}, tmp_path, renderer=render_study)
    worker.close()


def test_a_dask_sweep_without_workers_gives_up(proto, tmp_path):
    import threading

    distributed = pytest.importorskip("distributed")
    from capaman_nlp import sweep
    from capaman_nlp.exceptions import SolverError
    study = {"problem": proto, "model": "simplified", "block": 1,
             "vary": {"masses.payload": [0.1 * k for k in range(40)]}}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        threading.Timer(1.0, lambda: cluster.scale(0)).start()
        t = time.perf_counter()
        with pytest.raises(SolverError) as err:
            sweep(study, out=tmp_path / "o", dask=client, worker_timeout=2.0)
    assert err.value.status == "no_workers" and time.perf_counter() - t < 30
    assert (tmp_path / "o.partial" / "points").is_dir() and not (tmp_path / "o").exists()


def test_a_huge_integer_in_yaml_is_one_clear_error(tmp_path):
    from capaman_nlp.problem import load_problem as load
    path = tmp_path / "big.yaml"
    path.write_text("name: x\ngravity: " + "9" * 5000 + "\n")
    with pytest.raises(ProblemError) as e:
        load(path)
    assert e.value.key == "<file>" and "cannot read" in e.value.reason
