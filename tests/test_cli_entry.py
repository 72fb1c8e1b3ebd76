"""The command line as a tool among others: --version, a closed pipe, and what a sweep
says about points it did not solve itself.
"""

from __future__ import annotations

import subprocess
import sys

from helpers import ROOT, cli

import capaman_nlp


def test_version():
    r = cli("--version")
    assert (
        r.returncode == 0 and r.stdout.strip() == f"python -m capaman_nlp {capaman_nlp.__version__}"
    )


def test_a_closed_pipe_ends_the_command_quietly():
    """``inspect | head`` once ended in a BrokenPipeError traceback."""
    p = subprocess.Popen(
        [sys.executable, "-m", "capaman_nlp", "inspect"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )
    p.stdout.close()  # the reader is gone before anything is printed
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 1 and err == ""


def test_export_help_lists_every_format():
    r = cli("export", "--help")
    assert all(f in r.stdout for f in ("joint-trajectory", "csv", "gif"))


def test_a_sweep_says_which_points_it_took_from_an_earlier_run(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text(
        "name: s\nproblem: capaman_prototype\nmodel: simplified\nstart: initial\n"
        "vary:\n  masses.payload: [0.0, 0.5]\n"
    )
    out = str(tmp_path / "o")
    first = cli("sweep", str(study), "--out", out, "--no-plots")
    assert first.returncode == 0 and "earlier run" not in first.stdout
    again = cli("sweep", str(study), "--out", out, "--no-plots")
    assert "2 of 2 points were taken from the journal of an earlier run" in again.stdout
    assert "--fresh" in again.stdout and "0.00 points/s solved here" in again.stdout
    fresh = cli("sweep", str(study), "--out", out, "--no-plots", "--fresh")
    assert fresh.returncode == 0 and "earlier run" not in fresh.stdout
