"""Compiled per-node derivatives: the node's physics as C, built once and cached.

The per-node function y(alpha, alpha', alpha'', p) = (tau_i alpha_i' [W], tau [N m],
s [m], reach [-]) depends on the crank states and the machine only, so one compiled
library serves every trajectory size: the NLP chains it to the control points through
the constant B-spline basis (in MX), and each node's Jacobian keeps the true sparsity.
CasADi generates C for the function and its Jacobian (common subexpressions eliminated);
the system C compiler builds a shared library (in the background on a first run, which
uses the interpreted graph meanwhile), cached under ``$CAPAMAN_NLP_CACHE`` (default
``~/.cache/capaman_nlp``) by a hash of the generated code and the CasADi version. An index
file, keyed by the text of the modules that define the graph, the CasADi version and the
flags, names the library of the current code, so later runs load it without generating C
again (0.08 s a process). Without a compiler, or when compiling fails, the interpreted graph
is used and one warning says so. ``CAPAMAN_NLP_COMPILE=0`` turns compiling off.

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

A library is loaded only when it matches its record: ``NAME.so.json`` beside it holds its
size and SHA-256, written when it is built, and the index repeats them, so the warm path
checks the file without generating C. (``casadi.external`` maps the file: a truncated
library killed the process with SIGBUS and no message.) A library that does not match is
removed and built again, in the background on a first run, which uses the interpreted graph
meanwhile with one warning line. A stale index (unreadable, of the wrong types, naming a
library that is missing or differs from it) is passed over: the library is then found by
its code hash and checked against its own record. A library built before records existed
is loaded once in a child process, where a crash costs nothing, and recorded if that works.

A build works in a private folder of the cache, ``.NAME.PID@HOST.TOKEN.tmp`` (sources,
objects, the compiler's own temporaries through TMPDIR); the record and then the library
are renamed into place, under a lock of the cache folder, when complete, and the folder is
removed on the way out. Each compiler runs in its own process group, which is killed when
the build is interrupted (SIGINT; SIGTERM, which the CLI turns into an exception); on Linux
the compiler driver also gets SIGKILL when the building thread dies (``PR_SET_PDEATHSIG``),
e.g. when the process is killed with SIGKILL. The driver's own children (gcc's ``cc1``)
may then finish the stage they are in, writing only in the private folder: the next build,
or the next run that finds no usable library, removes the folders of builders that are gone
(and any such file older than an hour).
"""
from __future__ import annotations

import contextlib
import ctypes
import fcntl
import functools
import hashlib
import json
import os
import re
import secrets
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import casadi as ca

from ..model.machine import N_PARAM
from .nodes import node_function

CFLAGS: tuple[str, ...] = ("-O1", "-shared", "-fPIC")
HESSIAN_CFLAGS: tuple[str, ...] = ("-O0",)         # the second-order unit (see module doc)
STALE_S = 3600.0                                   # a temporary file this old is a dead build's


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


# -- records: a library is loaded only when it matches the size and SHA-256 of its build --

MISSING = "missing"
_NO_RECORD = "no record"
_LIBRARY_NAME = re.compile(r"capaman_node_[A-Za-z0-9_]+(-hess)?-[0-9a-f]{16}\.so")
_SHA256 = re.compile(r"[0-9a-f]{64}")


def record_path(library: Path) -> Path:
    """The record of ``library`` (its size and SHA-256, JSON), beside it."""
    return library.with_name(library.name + ".json")


def _digest(path: Path, size: int | None = None) -> tuple[int, str]:
    """(size, SHA-256) of the file; the digest is "" when its size is not ``size``."""
    with path.open("rb") as f:
        n = os.fstat(f.fileno()).st_size
        if size is not None and n != size:
            return n, ""
        h = hashlib.sha256()
        for block in iter(functools.partial(f.read, 1 << 20), b""):
            h.update(block)
    return n, h.hexdigest()


def _mismatch(library: Path, record: object) -> str | None:
    """Why ``library`` is not the file of ``record`` ({"size", "sha256"}); None when it is."""
    if not isinstance(record, dict):
        return "its record is not a JSON object"
    size, digest = record.get("size"), record.get("sha256")
    if type(size) is not int or not isinstance(digest, str) or not _SHA256.fullmatch(digest):
        return "its record has no integer size and hexadecimal sha256"
    try:
        if not stat.S_ISREG(library.stat().st_mode):
            return "not a regular file"
        n, actual = _digest(library, size)
    except FileNotFoundError:
        return MISSING
    except OSError as exc:
        return f"unreadable: {exc.strerror}"
    if n != size:
        return f"{n} bytes where its build had {size}"
    return None if actual == digest else "its SHA-256 is not its build's"


def _record_problem(library: Path) -> str | None:
    """Why ``library`` cannot be trusted by its record: :data:`MISSING`, ``"no record"``
    (built before records existed) or damage; None when it matches.
    """
    if not os.path.lexists(library):
        return MISSING
    try:
        text = record_path(library).read_text()
    except FileNotFoundError:
        return _NO_RECORD
    except (OSError, UnicodeDecodeError):
        return "its record is unreadable"
    try:
        record = json.loads(text)
    except ValueError:
        return "its record is not JSON"
    return _mismatch(library, record)


#: Run in a child process: load the library and evaluate every function the NLP calls.
_PROBE = """\
import sys
import casadi as ca
f = ca.external(sys.argv[1], sys.argv[2])
funs = [f, f.jacobian()]
if sys.argv[3] == "1":
    adj = f.reverse(1)
    funs += [adj, adj.jacobian()]
for g in funs:
    g(*[ca.DM.ones(g.sparsity_in(i)) for i in range(g.n_in())])
"""


def _probe(library: Path, model: str, second_order: bool) -> str | None:
    """Load a library without a record in a child process (a truncated one dies there of
    SIGBUS, not this process) and record it when that works; None then, else why not.
    """
    try:
        before = _digest(library)
        r = subprocess.run([sys.executable, "-c", _PROBE, f"capaman_node_{model}", str(library), str(int(second_order))],
                           stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
    except subprocess.TimeoutExpired:
        return "loading it in a child process did not end in 300 s"
    except OSError as exc:
        return f"unreadable: {exc.strerror}"
    if r.returncode < 0:
        try:
            name = signal.Signals(-r.returncode).name
        except ValueError:
            name = f"signal {-r.returncode}"
        return f"loading it killed a child process with {name}"
    if r.returncode != 0:
        return f"it does not load: {_load_error(r.stderr, library)}"
    with _locked(library.parent):
        problem = _record_problem(library)
        if problem == _NO_RECORD:
            try:
                if _digest(library) != before:
                    return "it changed while it was checked"
                _write_atomically(record_path(library), json.dumps({"size": before[0], "sha256": before[1]}))
            except OSError as exc:
                return f"unreadable: {exc.strerror}"
            return None
    return problem


def _usable(library: Path, model: str, second_order: bool) -> str | None:
    """None when ``library`` can be loaded; else :data:`MISSING`, or why it is damaged, in
    which case it and its record have been removed (a rebuild replaces them).
    """
    problem = _record_problem(library)
    if problem == _NO_RECORD:
        problem = _probe(library, model, second_order)
    if problem is None or problem == MISSING:
        return problem
    with _locked(library.parent):
        again = _record_problem(library)          # a concurrent build may have replaced it meanwhile
        if again is None or again == MISSING:
            return again
        for f in (library, record_path(library)):
            with contextlib.suppress(FileNotFoundError):
                f.unlink()
    return problem


def _damaged(library: Path, problem: str) -> str:
    return f"the cached library {library.name} was damaged ({problem}) and is removed"


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock of the cache folder (its own flock; best effort: none where
    the file system refuses one). Installing a library and removing a damaged one take it.
    """
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                                 # releases the lock


# -- temporary files: private names, renamed into place when complete, dead ones cleaned --

_TEMP = re.compile(r"\.(?P<base>.+)\.(?P<pid>\d+)@(?P<host>[^@/]*)\.[0-9a-f]+\.tmp")
_OLD_TEMP = re.compile(r"\.capaman_node_[^./]+\.\d+(\.\d+)?\.(c|o|so)|\.capaman_node_[^/]*\.index-[0-9a-f]+\.\d+")


def _temp_name(base: str) -> str:
    """``.BASE.PID@HOST.TOKEN.tmp``: whose it is, for :func:`clean_stale`."""
    return f".{base}.{os.getpid()}@{socket.gethostname()}.{secrets.token_hex(4)}.tmp"


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(_temp_name(path.name))
    try:
        with tmp.open("x") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError):
        return False
    return True


def clean_stale(folder: Path | None = None) -> list[Path]:
    """Remove the temporary files and build folders of builders that are gone (this host's,
    by process id; any older than :data:`STALE_S`, e.g. another host's); the removed paths.
    """
    folder = cache_dir() if folder is None else folder
    host, now, removed = socket.gethostname(), time.time(), []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return []
    for p in entries:
        m = _TEMP.fullmatch(p.name)
        if m is None and _OLD_TEMP.fullmatch(p.name) is None:
            continue
        try:
            age = now - p.lstat().st_mtime
        except OSError:
            continue
        gone = m is not None and m["host"] == host and int(m["pid"]) != os.getpid() and not _alive(int(m["pid"]))
        if not (gone or age > STALE_S):
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                p.unlink()
        removed.append(p)
    return removed


# -- the index: which library the current source of the graph compiles to --

def cached_library(model: str, second_order: bool) -> Path | None:
    """The library of the current source from the index, without generating C; None if the
    index is missing, unreadable or does not match the library it names.
    """
    try:
        entry = json.loads(_index(model, second_order).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    name = entry.get("library") if isinstance(entry, dict) else None
    if not isinstance(name, str) or not _LIBRARY_NAME.fullmatch(name):
        return None
    path = cache_dir() / name
    return path if _mismatch(path, entry) is None else None


def _remember(model: str, second_order: bool, path: Path) -> None:
    """Write the index entry of ``path`` with its record (atomically; losing the race is harmless)."""
    try:
        record = json.loads(record_path(path).read_text())
        _write_atomically(_index(model, second_order),
                          json.dumps({"library": path.name, "size": record["size"], "sha256": record["sha256"]}))
    except (OSError, ValueError, KeyError, TypeError):
        return


# -- building --

@functools.lru_cache(maxsize=1)
def _prctl() -> Callable[..., int] | None:
    """The C library's ``prctl`` on Linux, else None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _die_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` that makes the child get SIGKILL when the thread that starts it
    dies (``prctl(PR_SET_PDEATHSIG)``; Linux only), and exit at once if it already has.
    """
    prctl, parent = _prctl(), os.getpid()
    if prctl is None:
        return None

    def arm() -> None:
        prctl(1, int(signal.SIGKILL), 0, 0, 0)       # 1 = PR_SET_PDEATHSIG
        if os.getppid() != parent:
            os._exit(1)

    return arm


def _run_compilers(cmds: list[list[str]], work: Path) -> list[str]:
    """Run ``cmds`` concurrently in ``work``, each in its own process group (killed if this
    is interrupted); the error output of those that failed.
    """
    env = dict(os.environ, TMPDIR=str(work))      # the compiler's own temporaries die with ``work``
    arm = _die_with_parent()
    procs: list[subprocess.Popen[str]] = []
    try:
        for cmd in cmds:
            procs.append(subprocess.Popen(cmd, cwd=work, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=arm))
        errors = [p.communicate()[1] for p in procs]
    except BaseException:
        for p in procs:
            if p.returncode is None:                 # not reaped: its group cannot be another's
                with contextlib.suppress(OSError):
                    os.killpg(p.pid, signal.SIGKILL)
        for p in procs:
            p.wait()
        raise
    return [e for p, e in zip(procs, errors) if p.returncode != 0]


def _compile(cc: str, units: list[tuple[str, str, tuple[str, ...]]], work: Path) -> Path:
    """Build ``work/lib.so`` from C ``units`` [(file name, source, flags)], each compiled on
    its own (concurrently) with its flags, then linked. Everything is named relative to
    ``work``, so the library does not depend on where it was built.
    """
    for name, code, _ in units:
        (work / name).write_text(code)
    if len(units) == 1:
        name, _, flags = units[0]
        failed = _run_compilers([[cc, *flags, name, "-o", "lib.so", "-lm"]], work)
    else:
        failed = _run_compilers([[cc, *[f for f in flags if f != "-shared"], "-fPIC", "-c", name, "-o", f"{k}.o"]
                                 for k, (name, _, flags) in enumerate(units)], work)
        if not failed:
            failed = _run_compilers([[cc, "-shared", *[f"{k}.o" for k in range(len(units))], "-o", "lib.so", "-lm"]], work)
    if failed:
        raise OSError(f"{cc} failed: {failed[0].strip()[-300:]}")
    return work / "lib.so"


def build_library(model: str, second_order: bool | None = None) -> tuple[Path, bool]:
    """The compiled library of ``model``, built if missing or damaged (one
    :class:`CompileWarning` says which); (path, built now). With ``second_order`` None
    (``python -m capaman_nlp compile``) both libraries are built and the first-order one
    is returned.
    """
    if second_order is None:
        try:
            first = build_library(model, False)
            second = build_library(model, True)
        finally:
            _stamp(model).unlink(missing_ok=True)
        return first[0], first[1] or second[1]
    path, code = library_path(model, second_order)
    root = path.parent
    clean_stale(root)
    problem = _usable(path, model, second_order)
    if problem is None:
        return path, False
    if problem != MISSING:
        _notice(f"damaged-{path.name}", f"{_damaged(path, problem)}; rebuilding it")
    cc = os.environ.get("CC") or "cc"
    found = shutil.which(cc)
    if found is None:
        raise OSError(f"no C compiler ({cc!r} not found)")
    root.mkdir(parents=True, exist_ok=True)
    work = root / _temp_name(path.stem)
    work.mkdir()
    try:
        fun = node_y_function(model)
        units: list[tuple[str, str, tuple[str, ...]]] = [(f"{fun.name()}.c", code, CFLAGS)]
        if second_order:
            units.append((f"hess_{fun.name()}.c", _source(f"hess_{fun.name()}", _second_order(fun)), HESSIAN_CFLAGS))
        lib = _compile(os.path.abspath(found), units, work)      # it runs in ``work``
        size, digest = _digest(lib)
        record = work / "record.json"
        record.write_text(json.dumps({"size": size, "sha256": digest}))
        with _locked(root):
            if _record_problem(path) is not None:     # else a concurrent build installed it meanwhile
                os.replace(record, record_path(path))  # the record first: a library never lacks one
                os.replace(lib, path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return path, True


_LOADED: dict[tuple[str, bool], ca.Function] = {}
_WARNED: set[str] = set()


def _notice(key: str, text: str) -> None:
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(text, CompileWarning, stacklevel=3)


def _one_line(text: str) -> str:
    """The first line of an error, without CasADi's ``.../file.cpp:335: `` prefix, at most 200 characters."""
    line = next((ln.strip() for ln in text.splitlines() if ln.strip()), "")
    line = re.sub(r"^\S*\.(cpp|hpp|c|h):\d+:\s*", "", line)
    return line if len(line) <= 200 else line[:197] + "..."


def _load_error(text: str, path: Path) -> str:
    """The dynamic loader's reason in CasADi's error of loading ``path`` (it lists every
    folder it searched, 25 lines), else the error's last line, in one line.
    """
    prefix = f"Error code: {path}: "
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    why = next((ln[len(prefix):] for ln in lines if ln.startswith(prefix)), "")
    return _one_line(why or (lines[-1] if lines else "?"))


def _load(model: str, path: Path) -> ca.Function:
    """``casadi.external`` of the library, with the loader's reason in one line on failure."""
    try:
        return ca.external(f"capaman_node_{model}", str(path))
    except RuntimeError as exc:
        raise OSError(f"{path.name} does not load: {_load_error(str(exc), path)}") from None


def compiled_node_function(model: str, wait: bool = False, second_order: bool = False) -> ca.Function | None:
    """The compiled per-node function (with its Jacobian; with ``second_order``, also the
    Hessian of its weighted outputs) of ``model``, or None.

    With the library in the cache (and matching its record) it is loaded at once. Without
    it, or when it is damaged (then removed), ``wait`` builds it now (about 2 s, 5 s with
    second order: ``python -m capaman_nlp compile``, the tests); otherwise both libraries
    are built in a background process and this run uses the interpreted graph, so a first
    run on an empty cache is no slower than an interpreted one. None, with one
    :class:`CompileWarning`, when compiling is off or impossible here.
    """
    if (model, second_order) in _LOADED:
        return _LOADED[(model, second_order)]
    if os.environ.get("CAPAMAN_NLP_COMPILE", "1") == "0":
        return None
    cc = os.environ.get("CC") or "cc"
    try:
        path = cached_library(model, second_order)
        if path is None:
            path = library_path(model, second_order)[0]
            problem = _usable(path, model, second_order)
            if problem is not None:
                clean_stale(path.parent)
                if shutil.which(cc) is None:
                    raise OSError(f"no C compiler ({cc!r} not found)")
                if not wait:
                    started = _build_in_background(model, path)
                    if problem != MISSING:
                        _notice(f"damaged-{path.name}", f"{_damaged(path, problem)}; rebuilding it in the background, "
                                "this run uses the interpreted graph")
                    elif started:
                        _notice(f"bg-{model}", f"compiling the {model} model's derivatives in the background "
                                "(about 5 s, once); this run uses the interpreted graph")
                    return None
                if problem != MISSING:
                    _notice(f"damaged-{path.name}", f"{_damaged(path, problem)}; rebuilding it")
                path, _ = build_library(model, second_order)
            _remember(model, second_order, path)
        fun = _load(model, path)
    except (OSError, RuntimeError) as exc:
        _notice(f"off-{model}", f"compiled derivatives unavailable ({_one_line(str(exc))}); using the interpreted graph")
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


def _build_in_background(model: str, path: Path) -> bool:
    """Start ``python -m capaman_nlp compile --model MODEL`` detached (it builds both
    libraries), once per minute at most; whether it was started now.
    """
    stamp = _stamp(model)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if stamp.exists() and time.time() - stamp.stat().st_mtime < 60:
            return False                        # another process is building it
        stamp.write_text(str(os.getpid()))
        subprocess.Popen([sys.executable, "-m", "capaman_nlp", "compile", "--model", model],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True, preexec_fn=_background_priority)
    except OSError:
        return False
    return True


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
