"""The system C compiler: its flags, and one library built from C units.

The first-order unit is compiled at :data:`CFLAGS`, the second-order one at
:data:`HESSIAN_CFLAGS` (-O0: gcc takes ~30 s over the 85k-instruction function at -O1,
register allocation mostly, against ~3 s at -O0), each on its own and at once, and both
are linked into one library. The flags are part of the library's name (:mod:`.index`):
other flags build another library. They are read when a library is named or built, so a
test may set them for its process (``compiler.CFLAGS = ...``).

Each compiler runs in its own process group, in the build's private folder (with TMPDIR
there, so its own temporaries die with the folder); the group is killed when the build is
interrupted (SIGINT; SIGTERM, which the CLI turns into an exception). On Linux the
compiler driver also gets SIGKILL when the building thread dies (``PR_SET_PDEATHSIG``),
e.g. when the process is killed with SIGKILL. The driver's own children (gcc's ``cc1``)
may then finish the stage they are in, writing only in the private folder, which the next
build removes (:func:`.cache.clean_stale`).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

CFLAGS: tuple[str, ...] = ("-O1", "-shared", "-fPIC")
HESSIAN_CFLAGS: tuple[str, ...] = ("-O0",)  # the second-order unit (see module doc)

#: One C unit of a library: (file name, C source, compiler flags).
Unit = tuple[str, str, tuple[str, ...]]


def find_compiler() -> str:
    """The absolute path of ``$CC`` (default ``cc``); OSError when there is none."""
    cc = os.environ.get("CC") or "cc"
    found = shutil.which(cc)
    if found is None:
        raise OSError(f"no C compiler ({cc!r} not found)")
    return os.path.abspath(found)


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
        prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        if os.getppid() != parent:
            os._exit(1)

    return arm


def run_compilers(cmds: list[list[str]], work: Path) -> list[str]:
    """Run ``cmds`` concurrently in ``work``, each in its own process group (killed if this
    is interrupted); the error output of those that failed.
    """
    env = dict(os.environ, TMPDIR=str(work))  # the compiler's own temporaries die with ``work``
    arm = _die_with_parent()
    procs: list[subprocess.Popen[str]] = []
    try:
        for cmd in cmds:
            procs.append(
                subprocess.Popen(
                    cmd,
                    cwd=work,
                    env=env,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.PIPE,
                    text=True,
                    start_new_session=True,
                    preexec_fn=arm,
                )
            )
        errors = [p.communicate()[1] for p in procs]
    except BaseException:
        for p in procs:
            if p.returncode is None:  # not reaped: its group cannot be another's
                with contextlib.suppress(OSError):
                    os.killpg(p.pid, signal.SIGKILL)
        for p in procs:
            p.wait()
        raise
    return [e for p, e in zip(procs, errors) if p.returncode != 0]


def compile_library(cc: str, units: list[Unit], work: Path) -> Path:
    """Build ``work/lib.so`` from C ``units``, each compiled on its own (concurrently) with
    its flags, then linked. Everything is named relative to ``work``, so the library does
    not depend on where it was built. OSError with the compiler's last words on failure.
    """
    for name, code, _ in units:
        (work / name).write_text(code)
    if len(units) == 1:
        name, _, flags = units[0]
        failed = run_compilers([[cc, *flags, name, "-o", "lib.so", "-lm"]], work)
    else:
        objects = [f"{k}.o" for k in range(len(units))]
        failed = run_compilers(
            [
                [cc, *[f for f in flags if f != "-shared"], "-fPIC", "-c", name, "-o", obj]
                for obj, (name, _, flags) in zip(objects, units)
            ],
            work,
        )
        if not failed:
            failed = run_compilers([[cc, "-shared", *objects, "-o", "lib.so", "-lm"]], work)
    if failed:
        raise OSError(f"{cc} failed: {failed[0].strip()[-300:]}")
    return work / "lib.so"
