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
do not race. An index file, keyed by the text of the modules that define the graph, the
CasADi version and the flags, names the library of the current code, so later runs load
it without generating C again (0.08 s a process). Without a compiler, or when compiling
fails, the interpreted graph is used and one warning says so. ``CAPAMAN_NLP_COMPILE=0`` turns compiling off.

Second derivatives (the exact-Hessian NLP) come from a second library that holds, besides
y and its Jacobian, the reverse-mode function ``adj1`` (lambda^T dy/d(alpha, alpha',
alpha'', p)) and *its* Jacobian, i.e. the Hessian of the weighted outputs lambda^T y.
CasADi's external loads derivatives by name (``jac_F``, ``adj1_F``, ``jac_adj1_F``), so
the MX graph of the NLP, differentiated twice, runs that compiled Hessian at every node
and chains it through the constant basis. That unit is compiled at ``HESSIAN_CFLAGS``
(-O0: gcc takes ~30 s over the 85k-instruction function at -O1, register allocation
mostly, against ~3 s at -O0), the first-order unit at ``CFLAGS``, and both are linked
into one library. Its name carries the hash of the first-order code (which fixes the
graph, hence its derivatives for one CasADi version) and both sets of flags.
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

CFLAGS: tuple[str, ...] = ("-O1", "-shared", "-fPIC")
HESSIAN_CFLAGS: tuple[str, ...] = ("-O0",)         # the second-order unit (see module doc)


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


def _source(name: str, funs: list[ca.Function]) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)                       # CasADi's generator writes into the working directory
        try:
            cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
            for f in funs:
                cg.add(f)
            cg.generate()
            return Path(f"{name}.c").read_text()
        finally:
            os.chdir(cwd)


def _second_order(fun: ca.Function) -> list[ca.Function]:
    """``adj1_F`` (reverse mode, one direction) and ``jac_adj1_F``: the names CasADi's
    external looks up for the reverse derivative of F and for the derivative of that.
    """
    adj = fun.reverse(1)
    return [adj, adj.jacobian()]


def library_path(model: str, second_order: bool = False) -> tuple[Path, str]:
    """(cache path of the library, first-order C source) for ``model``; the name carries
    the code hash (and, for the second-order library, the flags of both units).
    """
    fun = node_y_function(model)
    code = _source(fun.name(), [fun, fun.jacobian()])
    parts = [code, ca.CasadiMeta.version(), " ".join(CFLAGS)]
    if second_order:
        parts += ["adj1, jac_adj1", " ".join(HESSIAN_CFLAGS)]
    key = hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]
    return cache_dir() / f"{fun.name()}{'-hess' if second_order else ''}-{key}.so", code


#: Modules whose text fixes the per-node graph: an index keyed by their hash finds the
#: library without generating C again (0.08 s of every run).
GRAPH_SOURCES = ("model/machine.py", "model/kinematics.py", "model/dynamics.py", "transcription/nodes.py",
                 "transcription/compiled.py")


def _index(model: str, second_order: bool) -> Path:
    """Where the cache remembers which library the current source of the graph compiles to."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256("\n".join([ca.CasadiMeta.version(), " ".join(CFLAGS), " ".join(HESSIAN_CFLAGS)]).encode())
    for rel in GRAPH_SOURCES:
        h.update((root / rel).read_bytes())
    return cache_dir() / f"capaman_node_{model}{'-hess' if second_order else ''}.index-{h.hexdigest()[:16]}"


def cached_library(model: str, second_order: bool) -> Path | None:
    """The library of the current source from the index, without generating C; None if unknown."""
    try:
        path = cache_dir() / _index(model, second_order).read_text().strip()
    except OSError:
        return None
    return path if path.is_file() and path.suffix == ".so" else None


def _remember(model: str, second_order: bool, path: Path) -> None:
    """Write the index entry of ``path`` (atomically; losing the race is harmless)."""
    index = _index(model, second_order)
    tmp = index.with_name(f".{index.name}.{os.getpid()}")
    try:
        tmp.write_text(path.name)
        os.replace(tmp, index)
    except OSError:
        tmp.unlink(missing_ok=True)


def _compile(cc: str, units: list[tuple[str, tuple[str, ...]]], tag: Path, out: Path) -> None:
    """Build the shared library ``out`` from C ``units`` [(source, flags)], each compiled
    on its own (concurrently) with its flags, then linked; files are named after ``tag``.
    """
    if len(units) == 1:
        src = Path(f"{tag}.c")
        src.write_text(units[0][0])
        jobs = [([cc, *units[0][1], str(src), "-o", str(out), "-lm"], src)]
    else:
        jobs = []
        for k, (code, flags) in enumerate(units):
            src = Path(f"{tag}.{k}.c")
            src.write_text(code)
            jobs.append(([cc, *[f for f in flags if f != "-shared"], "-fPIC", "-c", str(src), "-o",
                          f"{tag}.{k}.o"], src))
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for cmd, _ in jobs]
    errors = [p.communicate()[1] for p in procs]
    failed = [e for p, e in zip(procs, errors) if p.returncode != 0]
    if not failed and len(units) > 1:
        r = subprocess.run([cc, "-shared", *[f"{tag}.{k}.o" for k in range(len(jobs))], "-o", str(out), "-lm"],
                           capture_output=True, text=True)
        failed = [r.stderr] if r.returncode != 0 else []
    if failed:
        raise OSError(f"{cc} failed: {failed[0].strip()[-300:]}")


def build_library(model: str, second_order: bool | None = None) -> tuple[Path, bool]:
    """The compiled library of ``model``, built if missing; (path, built now). With
    ``second_order`` None (``python -m capaman_nlp compile``) both libraries are built and
    the first-order one is returned.
    """
    if second_order is None:
        try:
            first = build_library(model, False)
            second = build_library(model, True)
        finally:
            _stamp(model).unlink(missing_ok=True)
        return first[0], first[1] or second[1]
    path, code = library_path(model, second_order)
    if path.is_file():
        return path, False
    cc = os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise OSError(f"no C compiler ({cc!r} not found)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tag = path.parent / f".{path.stem}.{os.getpid()}"
    tmp = Path(f"{tag}.so")
    units: list[tuple[str, tuple[str, ...]]] = [(code, CFLAGS)]
    if second_order:
        fun = node_y_function(model)
        units.append((_source(f"hess_{fun.name()}", _second_order(fun)), HESSIAN_CFLAGS))
    try:
        _compile(cc, units, tag, tmp)
        os.replace(tmp, path)               # atomic: a concurrent builder's copy is identical
    finally:
        for f in path.parent.glob(f"{tag.name}.*"):
            f.unlink(missing_ok=True)
    return path, True


_LOADED: dict[tuple[str, bool], ca.Function] = {}
_WARNED: set[str] = set()


def _notice(key: str, text: str) -> None:
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(text, CompileWarning, stacklevel=3)


def compiled_node_function(model: str, wait: bool = False, second_order: bool = False) -> ca.Function | None:
    """The compiled per-node function (with its Jacobian; with ``second_order``, also the
    Hessian of its weighted outputs) of ``model``, or None.

    With the library in the cache it is loaded at once. Without it, ``wait`` builds it
    now (about 2 s, 5 s with second order: ``python -m capaman_nlp compile``, the tests);
    otherwise both libraries are built in a background process and this run uses the
    interpreted graph, so a first run on an empty cache is no slower than an interpreted
    one. None, with one :class:`CompileWarning`, when compiling is off or impossible here.
    """
    if (model, second_order) in _LOADED:
        return _LOADED[(model, second_order)]
    if os.environ.get("CAPAMAN_NLP_COMPILE", "1") == "0":
        return None
    cc = os.environ.get("CC") or "cc"
    try:
        known = cached_library(model, second_order)
        path = known or library_path(model, second_order)[0]
        if not path.is_file():
            if shutil.which(cc) is None:
                raise OSError(f"no C compiler ({cc!r} not found)")
            if not wait:
                _build_in_background(model, path)
                return None
            path, _ = build_library(model, second_order)
        fun = ca.external(f"capaman_node_{model}", str(path))
        if known is None:
            _remember(model, second_order, path)
    except (OSError, RuntimeError) as exc:
        _notice(f"off-{model}", f"compiled derivatives unavailable ({exc}); using the interpreted graph")
        return None
    _LOADED[(model, second_order)] = fun
    return fun


def _stamp(model: str) -> Path:
    """Marker of a background build of ``model``'s libraries (both orders) under way."""
    return cache_dir() / f".capaman_node_{model}.building"


def _background_priority() -> None:
    """In the forked child before exec: lowest CPU priority, so that the build (and the C
    compilers it starts) yields the cores to the foreground solve of a first run.
    """
    os.nice(19)


def _build_in_background(model: str, path: Path) -> None:
    """Start ``python -m capaman_nlp compile --model MODEL`` detached (it builds both
    libraries), once per minute at most.
    """
    stamp = _stamp(model)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if stamp.exists() and time.time() - stamp.stat().st_mtime < 60:
            return                              # another process is building it
        stamp.write_text(str(os.getpid()))
        subprocess.Popen([sys.executable, "-m", "capaman_nlp", "compile", "--model", model],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True, preexec_fn=_background_priority)
    except OSError:
        return
    _notice(f"bg-{model}", f"compiling the {model} model's derivatives in the background (about 5 s, once); "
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
