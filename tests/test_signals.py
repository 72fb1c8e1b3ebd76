"""Signals and child processes: Ctrl-C and SIGTERM end a command with one line and
no leftovers, and no child (pool worker, plot worker) outlives a killed parent.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import PROTO, ROOT, write_file

import capaman_nlp.cli as cli_module
from capaman_nlp import solve


# ------------------------------------------------------------------- signals
@pytest.mark.slow
@pytest.mark.parametrize(
    "sig, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]
)
def test_signals_end_with_one_line_and_no_leftovers(tmp_path, sig, code, word):
    out = tmp_path / "run"
    # a background job inherits SIGINT as ignored: give the child the default disposition back
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "capaman_nlp",
            "solve",
            "--problem",
            PROTO,
            "--out",
            str(out),
            "--ga-generations",
            "100000",
            "--progress",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler),
    )
    first = proc.stderr.readline()  # the GA's first progress line: inside the GA now
    assert first.startswith(("GA", "warning")), first
    while not first.startswith("GA"):
        first = proc.stderr.readline()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()  # never leave a 100000-generation GA behind
        proc.communicate()
        raise
    assert proc.returncode == code, err
    tail = [
        ln for ln in err.strip().splitlines() if not ln.startswith("GA")
    ]  # progress lines aside
    assert "Traceback" not in err and word in err and len(tail) <= 2, err
    assert list(tmp_path.iterdir()) == [], err


def _chained(cause: BaseException) -> None:
    try:
        raise cause
    except BaseException as exc:
        raise SystemError(
            "<function DM.__array__> returned a result with an exception set"
        ) from exc


@pytest.mark.parametrize(
    "cause, code, word",
    [(KeyboardInterrupt(), 130, "interrupted"), (cli_module._Terminated(), 143, "terminated")],
)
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
    alive = [
        k
        for k in kids
        if Path(f"/proc/{k}").exists()
        and "zombie" not in Path(f"/proc/{k}/status").read_text().lower()
    ]
    for k in alive:
        os.kill(k, signal.SIGKILL)
    return alive


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_pool_workers_die_with_their_parent(tmp_path):
    study = write_file(
        tmp_path,
        "s.yaml",
        f"problem: {PROTO}\nmodel: simplified\nblock: 1\n"
        "vary:\n  masses.payload: {range: [0.0, 5.0, 200]}\n",
    )
    assert (
        _children_outlive_a_kill(
            [
                sys.executable,
                "-m",
                "capaman_nlp",
                "sweep",
                study,
                "--workers",
                "2",
                "--out",
                str(tmp_path / "o"),
                "--quiet",
            ],
            at_least=2,
        )
        == []
    )


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_plot_worker_ends_with_a_killed_solve(tmp_path):
    """The figures' process waits for its job on a pipe: a killed parent must end it (it
    held its own copy of the parent's end, so it waited for ever).
    """
    assert (
        _children_outlive_a_kill(
            [
                sys.executable,
                "-m",
                "capaman_nlp",
                "solve",
                "--problem",
                str(PROTO),
                "--ga-generations",
                "2000",
                "--out",
                str(tmp_path / "o"),
                "--quiet",
            ],
            at_least=1,
        )
        == []
    )


def test_a_dead_plot_worker_is_one_clear_error(tmp_path):
    """Killed (say, out of memory) before it drew: one RuntimeError that says so, and close()
    after it raises nothing (it used to hide the first error behind a BrokenPipeError).
    """
    from capaman_nlp.reports.plot_worker import PlotWorker
    from capaman_nlp.reports.study_files import render_study

    worker = PlotWorker()
    if worker._proc is None:
        pytest.skip("no fork here: the figures are drawn in-process")
    os.kill(worker._proc.pid, signal.SIGKILL)
    worker._proc.join()
    with pytest.raises(RuntimeError, match="died"):
        worker.render(
            {"study": {"name": "s", "model": "simplified"}, "rows": []},
            tmp_path,
            renderer=render_study,
        )
    worker.close()


@pytest.mark.slow
def test_a_dask_sweep_without_workers_gives_up(proto, tmp_path):
    import threading

    distributed = pytest.importorskip("distributed")
    from capaman_nlp import sweep
    from capaman_nlp.exceptions import SolverError

    study = {
        "problem": proto,
        "model": "simplified",
        "block": 1,
        "vary": {"masses.payload": [0.1 * k for k in range(40)]},
    }
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        threading.Timer(1.0, lambda: cluster.scale(0)).start()
        t = time.perf_counter()
        with pytest.raises(SolverError) as err:
            sweep(study, out=tmp_path / "o", dask=client, worker_timeout=2.0)
    assert err.value.status == "no_workers" and time.perf_counter() - t < 30
    assert (tmp_path / "o.partial" / "points").is_dir() and not (tmp_path / "o").exists()


def test_a_signal_a_c_call_swallowed_is_raised_by_the_next_generation(proto):
    """The CLI's handlers remember the exception they raise (capaman_nlp.interrupts): when a
    threaded CasADi call consumed it, the GA's loop raises it at its next generation instead
    of running all its generations (a 100 000-generation GA once ran on under load).
    """
    from capaman_nlp import interrupts
    from capaman_nlp.planning.ga import GASettings

    interrupts.remember(KeyboardInterrupt())
    seen = []
    try:
        with pytest.raises(KeyboardInterrupt):
            solve(
                proto,
                model="simplified",
                ga=GASettings(generations=1000),
                progress=lambda gen, *a: seen.append(gen),
            )
    finally:
        interrupts.clear()
    assert seen == [1]
