"""Helpers shared by the tests (imported as ``from helpers import ...``; the fixtures are
in conftest.py): problem data to edit, random machines, and the command line run
in-process or as a process.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

from capaman_nlp import problem_from_dict
from capaman_nlp.model.kinematics import pose_function

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
PROTO = str(PROBLEMS / "capaman_prototype.yaml")


def base_dict(**over) -> dict:
    """A valid prototype problem as plain data, with top-level sections replaced by ``over``."""
    d = {
        "name": "t",
        "geometry": {
            "a": 0.2,
            "b": 0.08,
            "h": 0.116,
            "r_p": 0.1095,
            "r_b": 0.1095,
            "stroke": [-0.05, 0.05],
        },
        "masses": {"platform": 2.912, "crank": 0.103, "coupler": 0.547, "bar": 0.1},
        "trajectory": {
            "control_points": 8,
            "start_deg": [70, 60, 85],
            "end_deg": [85, 75, 95],
            "initial_time": 0.3,
        },
        "limits": {"alpha_deg": [[60, 90], [50, 120], [80, 100]], "time": [0.1, 0.5]},
        "objective": {"weights": [0.3, 0.3, 0.4]},
    }
    d.update(over)
    return d


def set_key(d: dict, dotted: str, value, create: bool = False) -> dict:
    """Set ``d[a][b][i] = value`` for ``dotted = "a.b.i"`` (``create``: missing dicts made);
    returns d.
    """
    parts = dotted.split(".")
    node = d
    for p in parts[:-1]:
        node = (
            node[int(p)]
            if isinstance(node, list)
            else (node.setdefault(p, {}) if create else node[p])
        )
    if isinstance(node, list):
        node[int(parts[-1])] = value
    else:
        node[parts[-1]] = value
    return d


def del_key(d: dict, dotted: str) -> dict:
    """Delete ``d[a][b]`` for ``dotted = "a.b"``; returns d."""
    parts = dotted.split(".")
    node = d
    for p in parts[:-1]:
        node = node[p]
    del node[parts[-1]]
    return d


def random_machine(seed: int):
    """A machine unlike the paper's two (other sizes, unequal r_p / r_b, heavy legs),
    with a start and end pose drawn until reachable and within its stroke.
    """
    rng = np.random.default_rng(seed)
    b = rng.uniform(0.05, 0.5)
    geo = {
        "a": float(rng.uniform(1.5, 3.0) * b),
        "b": float(b),
        "h": float(rng.uniform(0.5, 2.0) * b),
        "r_p": float(rng.uniform(1.0, 2.0) * b),
        "r_b": float(rng.uniform(1.0, 2.0) * b),
        "stroke": [-float(2 * b), float(2 * b)],
    }
    mas = {
        "platform": float(rng.uniform(1, 20)),
        "crank": float(rng.uniform(0.1, 2)),
        "coupler": float(rng.uniform(0.1, 2)),
        "bar": float(rng.uniform(0.1, 2)),
    }
    inertia = [float(x) for x in rng.uniform(0.5, 1.0, 2) * mas["platform"] * geo["r_p"] ** 2 / 4]
    inertia.append(float(inertia[0] + inertia[1]) * 0.9)
    d = base_dict(
        geometry=geo,
        masses=mas,
        platform_inertia=inertia,
        gravity=float(rng.uniform(5, 12)),
        name=f"random_{seed}",
    )
    d["limits"]["alpha_deg"] = [[60, 120]] * 3
    for _ in range(1000):
        start = rng.uniform(70, 110, 3).round(3).tolist()
        end = rng.uniform(70, 110, 3).round(3).tolist()
        d["trajectory"]["start_deg"], d["trajectory"]["end_deg"] = start, end
        try:
            return problem_from_dict(d)
        except Exception:
            continue
    raise RuntimeError("no reachable pose drawn")


def reachable_angles(problem, rng, count: int) -> np.ndarray:
    """(count, 3) random crank angles [rad] where the pose exists (with margin)."""
    out = []
    p = problem.model_parameters
    while len(out) < count:
        a = np.radians(rng.uniform(55, 125, 3))
        reach = np.array(pose_function()(a, p)[3]).ravel()
        if np.all(reach > 0.05):
            out.append(a)
    return np.array(out)


def cli(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 120):
    """``python -m capaman_nlp ARGS`` in-process through ``cli.main`` (no interpreter to
    start): a CompletedProcess with the exit code and the captured output. ``env`` is
    applied for the call only; ``timeout`` is accepted for the signature of
    :func:`cli_process` and not enforced.
    """
    import capaman_nlp.cli as cli_module

    out, err = io.StringIO(), io.StringIO()
    old_cwd, old_env = Path.cwd(), dict(os.environ)
    try:
        os.chdir(cwd or ROOT)
        if env is not None:
            os.environ.clear()
            os.environ.update(env)
        with (
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(),
        ):
            warnings.simplefilter("default")  # every warning shows, as in a fresh process
            try:
                code = cli_module.main(list(args))
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(old_cwd)
        os.environ.clear()
        os.environ.update(old_env)
    return subprocess.CompletedProcess(["capaman_nlp", *args], code, out.getvalue(), err.getvalue())


def cli_process(*args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 120):
    """``python -m capaman_nlp ARGS`` as a process of its own (signals, killed parents)."""
    return subprocess.run(
        [sys.executable, "-m", "capaman_nlp", *args],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        env=env,
        timeout=timeout,
    )


def write_file(folder: Path, name: str, text: str) -> str:
    """Write ``text`` to ``folder/name``; its path as a string (a command-line argument)."""
    p = folder / name
    p.write_text(text)
    return str(p)


def result_folder(
    target: Path, marker: str = "solution.json", files: dict[str, str] | None = None
) -> Path:
    """A genuine result folder whose marker file is ``marker``, written by ``atomic_dir``
    (``files``: relative path -> text, folders made and listed as needed).
    """
    from capaman_nlp.reports.output import atomic_dir

    with atomic_dir(target, marker) as tmp:
        (tmp / marker).write_text("{}\n")
        for rel, text in (files or {}).items():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_text(text)
    return target


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` and its bytes (to show that nothing changed)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def one_line_error(r, *words: str) -> None:
    """Exit code 2, one short line on stderr holding every word, no traceback."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and len(lines[0]) < 400, r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]


def bench_script(name: str):
    """Import ``benchmarks/NAME.py`` (the scripts import their siblings by plain name, so
    the folder is on sys.path while a test module uses it); a generator for a fixture:
    ``yield from bench_script("bench_drake")``.
    """
    folder = str(Path(__file__).resolve().parents[1] / "benchmarks")
    sys.path.insert(0, folder)
    try:
        yield importlib.import_module(name)
    finally:
        sys.path.remove(folder)
