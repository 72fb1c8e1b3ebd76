"""Compiled per-node derivatives: the same numbers as the interpreted graph, a cache that
is reused and rebuilt when the code changes, a fallback without a compiler, no races.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest
from helpers import ROOT

from capaman_nlp.transcription import build_nlp
from capaman_nlp.transcription.compiled import compiled_node_function

# build now (a first run elsewhere builds in the background and stays interpreted)
pytestmark = pytest.mark.skipif(
    any(
        compiled_node_function(m, wait=True, second_order=h) is None
        for m in ("simplified", "complete")
        for h in (False, True)
    ),
    reason="no C compiler here",
)


@pytest.mark.parametrize("model", ["simplified", "complete"])
def test_compiled_and_interpreted_give_the_same_f_g_and_jacobian(proto, model):
    rng = np.random.default_rng(3)
    fast = build_nlp(proto, model, hessian="limited-memory", compiled=True)
    slow = build_nlp(proto, model, hessian="limited-memory", compiled=False)
    assert fast.compiled and not slow.compiled
    funs = [ca.Function("fgj", [n.x, n.p], [n.f, n.g, ca.jacobian(n.g, n.x)]) for n in (fast, slow)]
    for _ in range(3):
        x = fast.x0 * (1 + 0.01 * rng.standard_normal(fast.x0.size))
        a, b = (
            [np.array(v.full() if hasattr(v, "full") else v) for v in F(x, fast.p0)] for F in funs
        )
        for u, v in zip(a, b):
            assert np.max(np.abs(u - v)) <= 1e-12 * max(1.0, np.max(np.abs(v)))


@pytest.mark.parametrize("model", ["simplified", "complete"])
def test_compiled_and_interpreted_give_the_same_hessian_of_the_lagrangian(proto, model):
    """The exact-Hessian NLP runs the compiled Hessian of the weighted node outputs,
    chained through the basis: the Hessian of sigma f + lambda^T g equals the interpreted
    one, and so does the gradient of the Lagrangian in p (what sensitivities use).
    """
    rng = np.random.default_rng(5)
    fast = build_nlp(proto, model, hessian="exact", compiled=True)
    slow = build_nlp(proto, model, hessian="exact", compiled=False)
    assert fast.compiled and not slow.compiled

    def lagrangian(n):
        lam, sigma = ca.MX.sym("lam", n.g.shape[0]), ca.MX.sym("sigma")
        lag = sigma * n.f + ca.dot(lam, n.g)
        return ca.Function(
            "lagrangian_derivatives",
            [n.x, n.p, sigma, lam],
            [ca.hessian(lag, n.x)[0], ca.gradient(lag, n.p)],
        )

    funs = [lagrangian(n) for n in (fast, slow)]
    for _ in range(3):
        x = fast.x0 * (1 + 0.01 * rng.standard_normal(fast.x0.size))
        lam, sigma = rng.standard_normal(fast.g.shape[0]), rng.uniform(0.5, 2.0)
        (ha, ga), (hb, gb) = ([np.array(ca.DM(v)) for v in F(x, fast.p0, sigma, lam)] for F in funs)
        assert (
            np.max(np.abs(hb)) > 1.0 and np.count_nonzero(hb) > x.size
        )  # a real, non-trivial Hessian
        assert np.max(np.abs(ha - hb)) <= 1e-12 * np.max(np.abs(hb))
        assert np.max(np.abs(ga - gb)) <= 1e-12 * np.max(np.abs(gb))


@pytest.mark.parametrize("model", ["simplified", "complete"])
def test_the_fine_grid_check_reads_the_same_torques_compiled(proto, model, monkeypatch):
    """verify() takes its torques (the grid's and the held ones at the ends) from the
    compiled node where the cache has it: the same numbers as the interpreted graph (every
    field of the record), only faster.
    """
    import dataclasses
    import importlib

    from capaman_nlp.transcription.compiled import loaded_node_function

    verify_module = importlib.import_module("capaman_nlp.planning.verify")
    sampling = importlib.import_module("capaman_nlp.model.sampling")

    node, used = loaded_node_function(model), []
    assert node is not None
    evaluate = sampling.columnwise
    monkeypatch.setattr(
        sampling, "columnwise", lambda f, *a: used.append(f.name()) or evaluate(f, *a)
    )
    cp, T = proto.initial_control_points_rad, proto.trajectory.initial_time
    compiled = verify_module.verify(proto, model, cp, T, 0.3)
    assert used.count(node.name()) == 2  # the grid's and the ends' torques: the library's
    used.clear()
    monkeypatch.setattr(verify_module, "loaded_node_function", lambda m: None)
    interpreted = verify_module.verify(proto, model, cp, T, 0.3)
    assert node.name() not in used
    assert dataclasses.asdict(compiled) == dataclasses.asdict(interpreted)  # bit for bit


def test_a_library_missing_from_the_cache_is_not_built_for_the_grid(tmp_path, monkeypatch):
    from capaman_nlp.transcription.compiled import loading

    monkeypatch.setenv("CAPAMAN_NLP_CACHE", str(tmp_path / "empty"))
    monkeypatch.setattr(loading, "_LOADED", {})
    assert loading.loaded_node_function("complete") is None
    assert not (tmp_path / "empty").exists() or not any((tmp_path / "empty").iterdir())


def test_the_node_jacobian_has_the_spline_support(proto):
    """Each point's torques depend on exactly the degree + 1 control points per leg whose
    basis functions are non-zero there: the Jacobian keeps the true sparsity.
    """
    from capaman_nlp.model.bspline import ClampedBSpline
    from capaman_nlp.transcription.compiled import compiled_map

    spline = ClampedBSpline(10, 3)
    u = np.linspace(0.0, 1.0, 23)
    A = [ca.DM(spline.basis_matrix(u, k).T) for k in range(3)]
    nodes = compiled_map(compiled_node_function("complete"), spline.n, A)
    CP, T, P = ca.MX.sym("cp", 3, spline.n), ca.MX.sym("T"), ca.MX.sym("p", 13)
    tau = nodes(CP, T, P)[1]  # (3, N)
    sp = np.array(ca.DM(ca.jacobian(ca.vec(tau), ca.vec(CP)).sparsity(), 1)).astype(bool)
    # alpha, alpha', alpha'' at a point: the control points of its knot span (fewer at u = 0, 1)
    support = np.any([np.abs(spline.basis_matrix(u, k)) > 0 for k in range(3)], axis=0)  # (N, n)
    for j in range(len(u)):
        for i in range(3):
            row = (
                sp[j * 3 + i].reshape(spline.n, 3).T
            )  # vec is column-major: (3, n) of leg k, point l
            for k in range(3):
                assert np.array_equal(row[k], support[j]), (j, i, k)
    assert support.sum(axis=1).max() == spline.degree + 1 and sp.sum() == 3 * 3 * support.sum()


def _run(args, env, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "capaman_nlp", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
    )


def _copy_of(compiled_cache, tmp_path):
    shutil.copytree(compiled_cache, tmp_path / "cache")
    return dict(os.environ, CAPAMAN_NLP_CACHE=str(tmp_path / "cache"))


# the default suite's catch of a library name that ignores the compiler flags
def test_the_cache_is_reused_and_rebuilt_for_other_code(compiled_cache, tmp_path):
    env = _copy_of(compiled_cache, tmp_path)
    second = _run(["compile", "--model", "simplified"], env)
    assert second.returncode == 0 and "cached" in second.stdout
    libs = sorted((tmp_path / "cache").glob("*.so"))  # first order; with the Hessian
    assert len(libs) == 2 and sum("-hess-" in p.name for p in libs) == 1
    assert not [p for p in (tmp_path / "cache").iterdir() if p.name.startswith(".")]
    code = (
        "import capaman_nlp.transcription.compiled as c; "
        "import capaman_nlp.transcription.compiled.compiler as cc; "
        "cc.CFLAGS = ('-O0', '-shared', '-fPIC'); print(c.build_library('simplified', False))"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
    )
    assert r.returncode == 0 and "True" in r.stdout  # other flags: another library, built
    assert len(list((tmp_path / "cache").glob("*.so"))) == 3


@pytest.mark.slow
def test_without_a_compiler_the_interpreted_graph_is_used_with_one_notice(tmp_path):
    env = dict(os.environ, CAPAMAN_NLP_CACHE=str(tmp_path / "empty"), CC="/nonexistent/cc")
    r = _run(
        ["solve", "--start", "initial", "--no-plots", "--out", str(tmp_path / "o")],
        env,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("compiled derivatives unavailable") == 1
    import json

    assert json.loads((tmp_path / "o" / "solution.json").read_text())["solver"]["compiled"] is False


#: What ``compile --model simplified`` runs, at -O0: the race, not the optimiser, is tested.
WARM_AT_O0 = (
    "import capaman_nlp.transcription.compiled as c; "
    "import capaman_nlp.transcription.compiled.compiler as cc; "
    "cc.CFLAGS = ('-O0', '-shared', '-fPIC'); c.build_library('simplified')"
)


@pytest.mark.slow  # two cold builds at once (the smaller model: the race, not the size, is tested)
def test_two_processes_warming_the_cache_at_once_both_succeed(tmp_path):
    env = dict(os.environ, CAPAMAN_NLP_CACHE=str(tmp_path / "cache"))
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", WARM_AT_O0],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    files = sorted(f.name for f in (tmp_path / "cache").iterdir())
    libs = [f for f in files if f.endswith(".so")]  # each with its record (size, SHA-256)
    assert len(libs) == 2 and files == sorted(libs + [f"{lib}.json" for lib in libs])


@pytest.mark.slow  # the one test that builds from cold, in the background of a solve
def test_a_cold_cache_runs_interpreted_and_builds_in_the_background(tmp_path):
    import json
    import time

    env = dict(os.environ, CAPAMAN_NLP_CACHE=str(tmp_path / "cache"))
    r = _run(
        ["solve", "--start", "initial", "--no-plots", "--out", str(tmp_path / "a")],
        env,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert "in the background" in r.stderr
    assert json.loads((tmp_path / "a" / "solution.json").read_text())["solver"]["compiled"] is False
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "cache").glob("*.so")):
        time.sleep(0.5)
    assert list((tmp_path / "cache").glob("*.so"))
    r = _run(
        ["solve", "--start", "initial", "--no-plots", "--out", str(tmp_path / "a")],
        env,
        cwd=tmp_path,
    )
    assert r.returncode == 0 and "background" not in r.stderr
    assert json.loads((tmp_path / "a" / "solution.json").read_text())["solver"]["compiled"] is True


def test_the_exact_hessian_planner_runs_compiled(proto):
    from capaman_nlp import Planner

    sol = Planner(proto, "complete", hessian="exact", fallback=False).solve()
    assert sol.ok and sol.solver.compiled and sol.solver.hessian == "exact"
    lbfgs = Planner(proto, "complete").solve()
    assert abs(sol.optimal.f - lbfgs.optimal.f) <= 1e-5 * lbfgs.optimal.f


@pytest.mark.slow
def test_a_warm_cache_loads_without_generating_c_again(compiled_cache, tmp_path):
    """The index (keyed by the graph's source, CasADi and flags) finds the library: no codegen."""
    env = _copy_of(compiled_cache, tmp_path)
    load = (
        "import capaman_nlp.transcription.compiled as c; "
        "print(c.compiled_node_function('simplified') is not None)"
    )
    first = subprocess.run(
        [sys.executable, "-c", load], capture_output=True, text=True, env=env, timeout=300
    )
    assert first.stdout.strip() == "True" and list((tmp_path / "cache").glob("*.index-*"))
    no_codegen = (
        "import capaman_nlp.transcription.compiled as c\n"
        "import capaman_nlp.transcription.compiled.loading as loading\n"
        "def boom(*a, **k): raise AssertionError('generated C again')\n"
        "loading.library_path = boom\n" + load.split("; ", 1)[1]
    )
    second = subprocess.run(
        [sys.executable, "-c", no_codegen], capture_output=True, text=True, env=env, timeout=300
    )
    assert second.returncode == 0 and second.stdout.strip() == "True", second.stderr


def test_the_index_key_follows_flags_and_source(monkeypatch):
    from capaman_nlp.transcription.compiled import compiler, index

    a = index.index_path("simplified", False)
    monkeypatch.setattr(compiler, "CFLAGS", ("-O0", "-shared", "-fPIC"))
    b = index.index_path("simplified", False)
    assert b != a  # other flags: another key
    monkeypatch.setattr(index, "GRAPH_SOURCES", index.GRAPH_SOURCES[:-1])
    assert index.index_path("simplified", False) != b  # other source text: another key
