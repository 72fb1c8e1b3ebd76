"""Compiled per-node derivatives: the node's physics as C, built once and cached.

The per-node function y(alpha, alpha', alpha'', p) = (tau_i alpha_i' [W], tau [N m],
s [m], reach [-]) depends on the crank states and the machine only, so one compiled
library serves every trajectory size: the NLP chains it to the control points through
the constant B-spline basis (in MX), and each node's Jacobian keeps the true sparsity.
CasADi generates C for the function and its Jacobian (common subexpressions eliminated);
the system C compiler builds a shared library (in the background on a first run, which
uses the interpreted graph meanwhile), cached under ``$CAPAMAN_NLP_CACHE`` (default
``~/.cache/capaman_nlp``) by a hash of the generated code and the CasADi version, written
under a temporary name and renamed into place, so concurrent first runs (a sweep's workers)
do not race. Without a compiler, or when compiling fails, the interpreted graph is used
and one warning says so. ``CAPAMAN_NLP_COMPILE=0`` turns compiling off.

Second derivatives are not compiled: the exact-Hessian NLP uses the interpreted graph.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca

from ..model.machine import N_PARAM
from .nodes import node_function

CFLAGS = ("-O1", "-shared", "-fPIC")


class CompileWarning(UserWarning):
    """Compiled derivatives are not available; the interpreted graph is used."""


def cache_dir() -> Path:
    """Where compiled libraries live (``$CAPAMAN_NLP_CACHE`` or ``~/.cache/capaman_nlp``)."""
    env = os.environ.get("CAPAMAN_NLP_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "capaman_nlp"


def node_y_function(model: str) -> ca.Function:
    """SX ``y(alpha[3], dalpha[3], ddalpha[3], p[13]) -> (11,)``: power, tau, s, reach."""
    q, dq, ddq = (ca.SX.sym(n, 3) for n in ("alpha", "dalpha", "ddalpha"))
    p = ca.SX.sym("p", N_PARAM)
    tau, s, reach = node_function(model)(q, dq, ddq, p)
    return ca.Function(f"capaman_node_{model}", [q, dq, ddq, p], [ca.vertcat(tau * dq, tau, s, reach)],
                       ["alpha", "dalpha", "ddalpha", "p"], ["y"], {"cse": True})


def _source(fun: ca.Function) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)                       # CasADi's generator writes into the working directory
        try:
            cg = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
            cg.add(fun)
            cg.add(fun.jacobian())
            cg.generate()
            return Path(f"{fun.name()}.c").read_text()
        finally:
            os.chdir(cwd)


def library_path(model: str) -> tuple[Path, str]:
    """(cache path of the library, C source) for ``model``; the name carries the code hash."""
    fun = node_y_function(model)
    code = _source(fun)
    key = hashlib.sha256("\n".join([code, ca.CasadiMeta.version(), " ".join(CFLAGS)]).encode()).hexdigest()[:16]
    return cache_dir() / f"{fun.name()}-{key}.so", code


def build_library(model: str) -> tuple[Path, bool]:
    """The compiled library of ``model``, built if missing; (path, built now)."""
    path, code = library_path(model)
    if path.is_file():
        return path, False
    cc = os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise OSError(f"no C compiler ({cc!r} not found)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tag = f".{path.stem}.{os.getpid()}"
    src, tmp = path.parent / f"{tag}.c", path.parent / f"{tag}.so"
    try:
        src.write_text(code)
        r = subprocess.run([cc, *CFLAGS, str(src), "-o", str(tmp), "-lm"], capture_output=True, text=True)
        if r.returncode != 0:
            raise OSError(f"{cc} failed: {r.stderr.strip()[-300:]}")
        os.replace(tmp, path)               # atomic: a concurrent builder's copy is identical
    finally:
        for f in (src, tmp, path.parent / f".{path.stem}.building"):
            f.unlink(missing_ok=True)
    return path, True


_LOADED: dict[str, ca.Function] = {}
_WARNED: set[str] = set()


def _notice(key: str, text: str) -> None:
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(text, CompileWarning, stacklevel=3)


def compiled_node_function(model: str, wait: bool = False) -> ca.Function | None:
    """The compiled per-node function (with its Jacobian) of ``model``, or None.

    With the library in the cache it is loaded at once. Without it, ``wait`` builds it
    now (about 2 s: ``python -m capaman_nlp compile``, the tests); otherwise it is built in
    a background process and this run uses the interpreted graph, so a first run on an
    empty cache is no slower than an interpreted one. None, with one
    :class:`CompileWarning`, when compiling is off or impossible here.
    """
    if model in _LOADED:
        return _LOADED[model]
    if os.environ.get("CAPAMAN_NLP_COMPILE", "1") == "0":
        return None
    cc = os.environ.get("CC") or "cc"
    try:
        path, _ = library_path(model)
        if not path.is_file():
            if shutil.which(cc) is None:
                raise OSError(f"no C compiler ({cc!r} not found)")
            if not wait:
                _build_in_background(model, path)
                return None
            path, _ = build_library(model)
        fun = ca.external(node_y_function(model).name(), str(path))
    except (OSError, RuntimeError) as exc:
        _notice(f"off-{model}", f"compiled derivatives unavailable ({exc}); using the interpreted graph")
        return None
    _LOADED[model] = fun
    return fun


def _build_in_background(model: str, path: Path) -> None:
    """Start ``python -m capaman_nlp compile --model MODEL`` detached, once per minute at most."""
    stamp = path.parent / f".{path.stem}.building"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if stamp.exists() and time.time() - stamp.stat().st_mtime < 60:
            return                              # another process is building it
        stamp.write_text(str(os.getpid()))
        subprocess.Popen([sys.executable, "-m", "capaman_nlp", "compile", "--model", model],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    except OSError:
        return
    _notice(f"bg-{model}", f"compiling the {model} model's derivatives in the background (about 2 s, once); "
            "this run uses the interpreted graph")


def compiled_map(fun: ca.Function, n: int, A: list[ca.DM]) -> ca.Function:
    """MX ``nodes(cp[3 x n], Tt, p) -> (power, tau, s, reach)`` at the N points whose basis
    rows are the columns of A[k] (n, N): alpha = cp A0, alpha' = cp A1 / Tt, alpha'' = cp A2 / Tt^2.
    """
    N = A[0].shape[1]
    A = [ca.sparsify(ca.DM(a)) for a in A]          # structural zeros: the Jacobian keeps the support
    CP, TT, P = ca.MX.sym("cp", 3, n), ca.MX.sym("Tt"), ca.MX.sym("p", N_PARAM)
    Y = fun.map(N, "serial")(ca.mtimes(CP, A[0]), ca.mtimes(CP, A[1]) / TT, ca.mtimes(CP, A[2]) / TT ** 2,
                             ca.repmat(P, 1, N))
    return ca.Function("nodes_compiled", [CP, TT, P], [Y[0:3, :], Y[3:6, :], Y[6:9, :], Y[9:11, :]],
                       ["cp", "Tt", "p"], ["power", "tau", "s", "reach"])
