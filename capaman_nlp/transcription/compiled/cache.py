"""The cache folder, which processes share: where it is, its lock, and the private
temporary files that are renamed into place when complete.

Libraries live under ``$CAPAMAN_NLP_CACHE`` (default ``~/.cache/capaman_nlp``), outside the
repository. Several processes may build, load or repair them at once (a sweep's workers),
so nothing is written under its final name: a build works in a private folder
``.NAME.PID@HOST.TOKEN.tmp`` (sources, objects, the compiler's temporaries), a file is
written as ``.NAME.PID@HOST.TOKEN.tmp`` and renamed, and installing a library or removing a
damaged one holds the lock of the folder. A builder that dies leaves its folder behind:
the next build, or the next run that finds no usable library, removes those of builders
that are gone (this host's, by process id) and any older than :data:`STALE_S`.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import secrets
import shutil
import socket
import time
from collections.abc import Iterator
from pathlib import Path

STALE_S = 3600.0  # a temporary file this old is a dead build's [s]

_TEMP = re.compile(r"\.(?P<base>.+)\.(?P<pid>\d+)@(?P<host>[^@/]*)\.[0-9a-f]+\.tmp")
_OLD_TEMP = re.compile(
    r"\.capaman_node_[^./]+\.\d+(\.\d+)?\.(c|o|so)|\.capaman_node_[^/]*\.index-[0-9a-f]+\.\d+"
)


def cache_dir() -> Path:
    """Where compiled libraries live (``$CAPAMAN_NLP_CACHE`` or ``~/.cache/capaman_nlp``)."""
    env = os.environ.get("CAPAMAN_NLP_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "capaman_nlp"


@contextlib.contextmanager
def locked(folder: Path) -> Iterator[None]:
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
        os.close(fd)  # releases the lock


def temp_name(base: str) -> str:
    """``.BASE.PID@HOST.TOKEN.tmp``: whose it is, for :func:`clean_stale`."""
    return f".{base}.{os.getpid()}@{socket.gethostname()}.{secrets.token_hex(4)}.tmp"


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` under a private name beside ``path`` and rename it to ``path``."""
    tmp = path.with_name(temp_name(path.name))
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


def _is_stale(p: Path, host: str, now: float) -> bool:
    """Whether ``p`` is a temporary file or build folder of a builder that is gone (this
    host's, by process id), or one older than :data:`STALE_S`.
    """
    m = _TEMP.fullmatch(p.name)
    if m is None and _OLD_TEMP.fullmatch(p.name) is None:
        return False
    try:
        age = now - p.lstat().st_mtime
    except OSError:
        return False
    gone = (
        m is not None
        and m["host"] == host
        and int(m["pid"]) != os.getpid()
        and not _alive(int(m["pid"]))
    )
    return gone or age > STALE_S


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
        if not _is_stale(p, host, now):
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                p.unlink()
        removed.append(p)
    return removed
