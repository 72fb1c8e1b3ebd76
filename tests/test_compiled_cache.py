"""A damaged cache of compiled derivatives never crashes a run, and a killed build leaves
nothing behind.

A library is checked against the size and SHA-256 of its build before ``casadi.external``
maps it (a truncated one killed the process with SIGBUS and no message): a damaged one is
removed and rebuilt, the run meanwhile interpreted with one short warning; a stale index is
passed over. A build killed by SIGTERM, SIGINT or SIGKILL leaves no compiler running and
no partial file once the next run has cleaned up.

Every load runs in a child process, so that a SIGBUS shows as a negative return code and
fails the test instead of killing pytest. The first-order library is built once for the
module (at -O0, ~3 s: the flags are part of its name, so it is a library of its own) and
copied into each test's own cache; the tests that build at the default flags are slow.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import ROOT

pytestmark = pytest.mark.skipif(
    shutil.which(os.environ.get("CC") or "cc") is None, reason="no C compiler here"
)

MODEL = "simplified"

#: Child: load the first-order library (argv: MODEL, wait|now, and "-O0" to build at -O0),
#: evaluate it, and print what happened as JSON. A rebuild in the background is recorded,
#: not started (unless "real-background").
LOAD = """\
import json, sys, warnings
import casadi as ca
import capaman_nlp.transcription.compiled as c
from capaman_nlp.transcription.compiled import compiler, loading
if "-O0" in sys.argv:
    compiler.CFLAGS = ("-O0", "-shared", "-fPIC")
scheduled = []
if "real-background" not in sys.argv:
    loading.build_in_background = lambda model, path: scheduled.append(path.name) or True
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    fun = c.compiled_node_function(sys.argv[1], wait=sys.argv[2] == "wait")
    if fun is not None:
        fun(*[ca.DM.ones(fun.sparsity_in(i)) for i in range(fun.n_in())])
said = [str(w.message) for w in caught if issubclass(w.category, c.CompileWarning)]
print(json.dumps({"compiled": fun is not None, "scheduled": scheduled, "warnings": said}))
"""

#: Child: ``build_library`` of the first-order library at -O0 (what ``compile`` runs).
BUILD = """\
import json, warnings
import capaman_nlp.transcription.compiled as c
from capaman_nlp.transcription.compiled import compiler
compiler.CFLAGS = ("-O0", "-shared", "-fPIC")
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    path, built = c.build_library("simplified", False)
print(json.dumps({"built": built, "warnings": [str(w.message) for w in caught]}))
"""


def _env(cache: Path, **extra: str) -> dict[str, str]:
    return dict(os.environ, CAPAMAN_NLP_CACHE=str(cache), CAPAMAN_NLP_COMPILE="1", **extra)


def _child(code: str, args: list[str], cache: Path, **extra: str) -> dict:
    r = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=_env(cache, **extra),
        timeout=300,
    )
    died = (
        f"signal {signal.Signals(-r.returncode).name}"
        if r.returncode < 0
        else f"exit {r.returncode}"
    )
    assert r.returncode == 0, f"the child died ({died}):\n{r.stderr[-3000:]}"
    return json.loads(r.stdout.strip().splitlines()[-1])


def _load(cache: Path, wait: bool = False, **extra: str) -> dict:
    return _child(LOAD, [MODEL, "wait" if wait else "now", "-O0"], cache, **extra)


def _library(cache: Path) -> Path:
    (lib,) = [p for p in cache.glob(f"capaman_node_{MODEL}-*.so") if "-hess-" not in p.name]
    return lib


def _index(cache: Path) -> Path:
    (index,) = cache.glob(f"capaman_node_{MODEL}.index-*")
    return index


def _whole(library: Path, size: int) -> bool:
    """``library``, truncated from ``size`` bytes, was rebuilt: full length again (a build
    elsewhere, as the shared cache's copy is, may differ by a few bytes) and its record
    (size, SHA-256) matches it.
    """
    from capaman_nlp.transcription.compiled.checksums import record_problem

    return library.stat().st_size > 0.9 * size and record_problem(library) is None


def _one_short_warning(out: dict, *words: str) -> str:
    assert len(out["warnings"]) == 1, out["warnings"]
    (w,) = out["warnings"]
    assert "\n" not in w and len(w) < 300, w  # one line, not CasADi's 25-line dump
    assert all(word in w for word in words), w
    return w


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache holding the first-order library (at -O0), its record and its index."""
    cache = tmp_path_factory.mktemp("built") / "cache"
    out = _load(cache, wait=True)
    assert out["compiled"] and not out["warnings"], out
    assert _library(cache).is_file() and _index(cache).is_file()
    return cache


@pytest.fixture
def cache(built: Path, tmp_path: Path) -> Path:
    """This test's copy of the built cache, to damage."""
    shutil.copytree(built, tmp_path / "cache")
    return tmp_path / "cache"


def test_a_good_cache_loads_compiled_without_a_word(cache):
    out = _load(cache)
    assert out == {"compiled": True, "scheduled": [], "warnings": []}


def test_a_missing_library_behind_the_index_runs_interpreted_and_schedules_a_rebuild(cache):
    lib = _library(cache)
    lib.unlink()  # its record and the index that names it stay
    out = _load(cache)
    assert not out["compiled"] and out["scheduled"] == [lib.name]
    _one_short_warning(out, "in the background")


@pytest.mark.slow
def test_a_truncated_library_does_not_crash_warns_once_and_is_rebuilt(cache):
    """The SIGBUS of issue 21: ``casadi.external`` of a .so cut to half its size."""
    lib = _library(cache)
    size = lib.stat().st_size
    os.truncate(lib, size // 2)
    out = _load(cache)  # a SIGBUS here fails _child's return-code check
    assert not out["compiled"] and out["scheduled"] == [lib.name]
    _one_short_warning(out, lib.name, "damaged", f"{size // 2} bytes", "background")
    assert not lib.exists()  # removed, for the rebuild
    rebuilt = _load(cache, wait=True)  # the rebuild (what the background process runs)
    assert rebuilt == {"compiled": True, "scheduled": [], "warnings": []}
    assert lib.stat().st_size == size
    assert _load(cache) == {"compiled": True, "scheduled": [], "warnings": []}  # the next run


@pytest.mark.parametrize(
    "damage",
    [
        "one byte changed",
        "empty",
        "truncated, no record",
        # more of the same kinds, in CI's slow run (each loads in a fresh process)
        *(
            pytest.param(d, marks=pytest.mark.slow)
            for d in ("garbage", "record unreadable", "record of wrong types", "empty, no record")
        ),
    ],
)
def test_a_damaged_library_is_not_loaded(cache, damage):
    lib = _library(cache)
    record = lib.with_name(lib.name + ".json")
    data = lib.read_bytes()
    if damage == "one byte changed":  # same size: only the digest tells
        lib.write_bytes(data[:-100] + bytes([data[-100] ^ 0xFF]) + data[-99:])
    elif damage.startswith("empty"):
        lib.write_bytes(b"")
    elif damage == "garbage":
        lib.write_bytes(os.urandom(len(data)))
    elif damage == "record unreadable":  # the index repeats the record: without it
        record.write_bytes(b"\xff\xfe{")  # (other source), the record is what counts
        _index(cache).unlink()
    elif damage == "record of wrong types":
        record.write_text(json.dumps({"size": str(len(data)), "sha256": 5}))
        _index(cache).unlink()
    elif damage == "truncated, no record":  # a library built before records existed
        os.truncate(lib, len(data) // 2)
    if damage.endswith("no record"):
        record.unlink()
    out = _load(cache)
    assert not out["compiled"] and out["scheduled"] == [lib.name], out
    w = _one_short_warning(out, "damaged")
    if damage == "truncated, no record":  # loaded in a child first: it died there, not here
        assert "SIGBUS" in w or "SIGSEGV" in w or "does not load" in w, w
    assert not lib.exists() and not record.exists()


def test_a_library_that_matches_its_record_but_does_not_load_warns_in_one_line(cache):
    """Not CasADi's 25 lines listing every folder it searched: the loader's reason."""
    import hashlib

    lib = _library(cache)
    junk = b"\x7fELF" + os.urandom(4000)
    lib.write_bytes(junk)
    entry = {"size": len(junk), "sha256": hashlib.sha256(junk).hexdigest()}
    lib.with_name(lib.name + ".json").write_text(json.dumps(entry))
    _index(cache).write_text(json.dumps(dict(entry, library=lib.name)))
    out = _load(cache)
    assert not out["compiled"] and not out["scheduled"]
    _one_short_warning(out, "unavailable", f"{lib.name} does not load: ")


def test_a_library_from_before_records_is_checked_in_a_child_and_recorded(cache):
    lib = _library(cache)
    record = lib.with_name(lib.name + ".json")
    kept = record.read_text()
    record.unlink()
    _index(cache).unlink()
    assert _load(cache) == {"compiled": True, "scheduled": [], "warnings": []}
    assert json.loads(record.read_text()) == json.loads(kept)


@pytest.mark.parametrize(
    "text",
    [
        "\x00\x01garbage",
        '{"library": "../../../etc/passwd", "size": 1, "sha256": "00"}',
        "OTHER DIGEST",
        # more of the same kinds, in CI's slow run (each loads in a fresh process)
        *(
            pytest.param(t, marks=pytest.mark.slow)
            for t in ("[1, 2]", '{"library": 5}', "old-format.so", "OTHER SIZE", "NO SUCH LIBRARY")
        ),
    ],
)
def test_a_corrupt_or_stale_index_is_passed_over(cache, text):
    """The index only saves generating C: the library is found by its code hash, checked
    against its own record, loaded, and the index written again.
    """
    lib, index = _library(cache), _index(cache)
    entry = json.loads(index.read_text())
    if text == "old-format.so":  # what earlier versions wrote: the bare name
        text = lib.name
    elif text == "OTHER SIZE":
        text = json.dumps(dict(entry, size=entry["size"] + 1))
    elif text == "OTHER DIGEST":
        text = json.dumps(dict(entry, sha256="0" * 64))
    elif text == "NO SUCH LIBRARY":
        text = json.dumps(dict(entry, library=f"capaman_node_{MODEL}-{'0' * 16}.so"))
    index.write_text(text)
    assert _load(cache) == {"compiled": True, "scheduled": [], "warnings": []}
    assert json.loads(index.read_text()) == entry


def test_a_corrupt_index_and_a_truncated_library_fall_back_without_a_crash(cache):
    lib, index = _library(cache), _index(cache)
    os.truncate(lib, lib.stat().st_size // 2)
    index.write_bytes(b"\xff" * 40)
    out = _load(cache)
    assert not out["compiled"] and out["scheduled"] == [lib.name]
    _one_short_warning(out, "damaged")


@pytest.mark.slow
def test_build_library_rebuilds_a_damaged_library_instead_of_calling_it_cached(cache):
    """What ``python -m capaman_nlp compile`` prints is 'built' or 'cached' as this says."""
    lib = _library(cache)
    size = lib.stat().st_size
    assert _child(BUILD, [], cache) == {"built": False, "warnings": []}
    os.truncate(lib, size // 2)
    out = _child(BUILD, [], cache)
    assert out["built"] is True
    _one_short_warning(out, "damaged", "rebuilding it")
    assert lib.stat().st_size == size
    assert _load(cache) == {"compiled": True, "scheduled": [], "warnings": []}


def test_a_failing_compiler_leaves_no_file_and_one_warning(tmp_path):
    cache = tmp_path / "cache"
    out = _load(cache, wait=True, CC="false")
    assert not out["compiled"]
    _one_short_warning(out, "unavailable", "false failed")
    assert list(cache.iterdir()) == []


# -- a killed build --


def _stat(pid: int) -> tuple[int, str, str] | None:
    """(parent, state, start time) of a process; None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return int(fields[1]), fields[0], fields[19]


def _descendants(pid: int) -> dict[int, str]:
    """{pid: start time} of the processes under ``pid``."""
    found: dict[int, str] = {}
    parents = {pid}
    while True:
        more = {}
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit() and int(entry.name) not in found:
                s = _stat(int(entry.name))
                if s is not None and s[0] in parents:
                    more[int(entry.name)] = s[2]
        if not more:
            return found
        found.update(more)
        parents = set(more)


def _running(procs: dict[int, str]) -> list[int]:
    """Those of ``procs`` still running (the same process: same start time; not a zombie)."""
    return [
        p
        for p, start in procs.items()
        if (s := _stat(p)) is not None and s[2] == start and s[1] != "Z"
    ]


def _start_compile(cache: Path, cc: str) -> tuple[subprocess.Popen[str], dict[int, str]]:
    """``python -m capaman_nlp compile`` of the first-order library with the compiler
    ``cc``, caught while the compiler's own child runs; the processes under it then.
    """
    proc = subprocess.Popen(
        [sys.executable, "-m", "capaman_nlp", "compile", "--model", MODEL],
        cwd=ROOT,
        env=_env(cache, CC=cc),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # not ignored, as in `cmd &`
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        kids = _descendants(proc.pid)
        if any(s is not None and s[0] in kids for s in map(_stat, kids)):
            return proc, kids
        time.sleep(0.05)
    proc.kill()
    pytest.fail(f"no compiler was seen running: {proc.communicate()}")


@pytest.fixture
def slow_cc(tmp_path: Path) -> Path:
    """A compiler that takes two minutes in a child of its own (as gcc's driver waits for cc1)."""
    cc = tmp_path / "slow-cc"
    cc.write_text("#!/bin/sh\nsleep 120\nexit 0\n")
    cc.chmod(0o755)
    return cc


@pytest.fixture
def reap():
    """Processes under a test's build, killed by id at the end if still running."""
    procs: dict[int, str] = {}
    yield procs
    for pid in _running(procs):
        os.kill(pid, signal.SIGKILL)


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux's /proc")


@pytest.mark.slow
@needs_proc
@pytest.mark.parametrize(
    "sig, code, word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")]
)
@pytest.mark.parametrize("compiler", ["slow", "cc"])
def test_a_compile_ended_by_a_signal_kills_its_compilers_and_leaves_no_file(
    tmp_path, slow_cc, reap, sig, code, word, compiler
):
    """With the slow compiler, the compile ends at once only if it kills the compiler's
    process group (else it waits two minutes for it); with cc, the real one is caught in cc1.
    """
    cache = tmp_path / "cache"
    proc, kids = _start_compile(cache, str(slow_cc) if compiler == "slow" else "cc")
    reap.update(kids)
    reap.update(_descendants(proc.pid))
    proc.send_signal(sig)  # the process only, as kill(1) does, not its group
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"the compile did not end on {sig.name}: {proc.communicate()}")
    assert proc.returncode == code and word in err, (proc.returncode, err)
    assert _running(reap) == []  # the compiler's process group was killed
    assert list(cache.iterdir()) == []  # no library, no partial file


@pytest.mark.slow
@needs_proc
def test_a_compile_killed_by_sigkill_takes_its_compiler_along_and_the_next_run_cleans_up(
    tmp_path, slow_cc, reap
):
    cache = tmp_path / "cache"
    proc, kids = _start_compile(cache, str(slow_cc))
    reap.update(kids)
    reap.update(_descendants(proc.pid))
    drivers = {p: s for p, s in reap.items() if (st := _stat(p)) is not None and st[0] == proc.pid}
    proc.kill()
    proc.communicate(timeout=60)
    deadline = time.time() + 10
    while _running(drivers) and time.time() < deadline:
        time.sleep(0.05)
    assert drivers and _running(drivers) == []  # PR_SET_PDEATHSIG: the compiler died with it
    # (its own children, like gcc's cc1, may finish their stage: the reap fixture ends them)
    assert list(cache.glob(f".capaman_node_{MODEL}-*.tmp")) and not list(cache.glob("*.so"))
    out = _load(cache)  # the next run: no library, so it cleans and schedules
    assert not out["compiled"] and out["scheduled"]
    assert list(cache.iterdir()) == []


def test_stale_temporary_files_are_removed_and_live_ones_kept(tmp_path):
    import socket

    from capaman_nlp.transcription.compiled.cache import STALE_S, clean_stale

    done = subprocess.Popen(["true"])
    done.wait()  # a process id that is gone
    host, me = socket.gethostname(), os.getpid()
    other = "elsewhere.example"
    names = {
        "dead": f".capaman_node_x-0123456789abcdef.{done.pid}@{host}.0a1b2c3d.tmp",
        "live": f".capaman_node_x-0123456789abcdef.{me}@{host}.0a1b2c3e.tmp",
        "other host, recent": f".capaman_node_x-0123456789abcdef.{done.pid}@{other}.0a1b2c3f.tmp",
        "other host, old": f".capaman_node_x-0123456789abcdef.{done.pid}@{other}.0a1b2c40.tmp",
        "old index temp": f".capaman_node_x.index-0123456789abcdef.{me}@{host}.0a1b2c41.tmp",
        "earlier version's, old": ".capaman_node_x-0123456789abcdef.4242.1.o",
        "earlier version's, recent": ".capaman_node_x-0123456789abcdef.4243.so",
        "a library": "capaman_node_x-0123456789abcdef.so",
        "a stamp": ".capaman_node_x.building",
    }
    for key, name in names.items():
        if key in ("dead", "live", "other host, recent", "other host, old"):
            (tmp_path / name).mkdir()
            (tmp_path / name / "unit.c").write_text("int x;\n")
        else:
            (tmp_path / name).write_text("x")
    old = time.time() - STALE_S - 60
    for key in ("other host, old", "old index temp", "earlier version's, old"):
        os.utime(tmp_path / names[key], (old, old))
    removed = {p.name for p in clean_stale(tmp_path)}
    assert removed == {
        names[k] for k in ("dead", "other host, old", "old index temp", "earlier version's, old")
    }
    assert {p.name for p in tmp_path.iterdir()} == {names[k] for k in names} - removed


# -- slow: the default flags, the real background build and the CLI --


def _compile(cache: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "capaman_nlp", "compile", "--model", MODEL],
        cwd=ROOT,
        env=_env(cache),
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
def test_compile_does_not_call_a_truncated_library_cached(compiled_cache, tmp_path):
    cache = tmp_path / "cache"
    shutil.copytree(compiled_cache, cache)
    (lib,) = [p for p in cache.glob(f"capaman_node_{MODEL}-*.so") if "-hess-" not in p.name]
    size = lib.stat().st_size
    os.truncate(lib, size // 2)
    r = _compile(cache)
    assert r.returncode == 0 and f"{MODEL}: built" in r.stdout and "cached" not in r.stdout, r
    assert r.stderr.count("warning:") == 1 and "damaged" in r.stderr, r.stderr
    assert _whole(lib, size)
    again = _compile(cache)
    assert again.returncode == 0 and f"{MODEL}: cached" in again.stdout and again.stderr == ""


@pytest.mark.slow
def test_a_truncated_library_is_rebuilt_in_the_background(compiled_cache, tmp_path):
    """End to end at the default flags: the run stays interpreted (one warning), the
    background ``compile`` rebuilds the library, and the next run loads it.
    """
    cache = tmp_path / "cache"
    shutil.copytree(compiled_cache, cache)
    args = [MODEL, "now", "real-background"]
    assert _child(LOAD, args, cache)["compiled"]  # writes the index
    (lib,) = [p for p in cache.glob(f"capaman_node_{MODEL}-*.so") if "-hess-" not in p.name]
    size = lib.stat().st_size
    os.truncate(lib, size // 2)
    out = _child(LOAD, args, cache)
    assert not out["compiled"] and not out["scheduled"]
    _one_short_warning(out, "damaged", "background")
    stamp = cache / f".capaman_node_{MODEL}.building"
    deadline = time.time() + 300
    while time.time() < deadline and stamp.exists():  # the background build removes it when done
        time.sleep(0.5)
    assert not stamp.exists() and _whole(lib, size)
    assert _child(LOAD, args, cache) == {"compiled": True, "scheduled": [], "warnings": []}
