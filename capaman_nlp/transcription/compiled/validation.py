"""Whether a cached library may be loaded, and the removal of a damaged one.

A library is loaded only when it matches its record (:mod:`.checksums`). One without a
record (built before records existed) is loaded once in a child process, where a crash
costs nothing (a truncated file dies there of SIGBUS, not in this process), and recorded if
that works. A library that does not match is removed with its record, under the lock of
the cache folder, so that a rebuild replaces it.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
from pathlib import Path

from .cache import locked, write_atomically
from .checksums import MISSING, NO_RECORD, digest, record_path, record_problem, record_text
from .messages import load_error

PROBE_TIMEOUT_S = 300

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


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def probe(library: Path, model: str, second_order: bool) -> str | None:
    """Load a library without a record in a child process (a truncated one dies there of
    SIGBUS, not this process) and record it when that works; None then, else why not.
    """
    try:
        before = digest(library)
        r = subprocess.run(
            [
                sys.executable,
                "-c",
                _PROBE,
                f"capaman_node_{model}",
                str(library),
                str(int(second_order)),
            ],
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return f"loading it in a child process did not end in {PROBE_TIMEOUT_S} s"
    except OSError as exc:
        return f"unreadable: {exc.strerror}"
    if r.returncode < 0:
        return f"loading it killed a child process with {_signal_name(-r.returncode)}"
    if r.returncode != 0:
        return f"it does not load: {load_error(r.stderr, library)}"
    with locked(library.parent):
        problem = record_problem(library)
        if problem != NO_RECORD:
            return problem
        try:
            if digest(library) != before:
                return "it changed while it was checked"
            write_atomically(record_path(library), record_text(*before))
        except OSError as exc:
            return f"unreadable: {exc.strerror}"
        return None


def usable(library: Path, model: str, second_order: bool) -> str | None:
    """None when ``library`` can be loaded; else :data:`.checksums.MISSING`, or why it is
    damaged, in which case it and its record have been removed (a rebuild replaces them).
    """
    problem = record_problem(library)
    if problem == NO_RECORD:
        problem = probe(library, model, second_order)
    if problem is None or problem == MISSING:
        return problem
    with locked(library.parent):
        again = record_problem(library)  # a concurrent build may have replaced it meanwhile
        if again is None or again == MISSING:
            return again
        for f in (library, record_path(library)):
            with contextlib.suppress(FileNotFoundError):
                f.unlink()
    return problem
