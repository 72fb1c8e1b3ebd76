"""A library's record: its size and SHA-256, written when it is built, checked before it
is loaded.

``casadi.external`` maps the library file: a truncated one killed the process with SIGBUS
and no message. So ``NAME.so.json`` beside each library holds ``{"size": bytes, "sha256":
64 hex digits}`` of its build (the index repeats them, :mod:`.index`), and a library is
loaded only when the file matches. The record is written before the library is renamed
into place, so a library never lacks one, except one built before records existed
(:data:`NO_RECORD`, checked in a child process: :mod:`.validation`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import stat
from pathlib import Path

MISSING = "missing"
NO_RECORD = "no record"
_SHA256 = re.compile(r"[0-9a-f]{64}")


def record_path(library: Path) -> Path:
    """The record of ``library`` (its size and SHA-256, JSON), beside it."""
    return library.with_name(library.name + ".json")


def record_text(size: int, sha256: str) -> str:
    """The JSON text of a record: ``{"size": size, "sha256": sha256}``."""
    return json.dumps({"size": size, "sha256": sha256})


def digest(path: Path, size: int | None = None) -> tuple[int, str]:
    """(size [bytes], SHA-256) of the file; the digest is "" when its size is not ``size``."""
    with path.open("rb") as f:
        n = os.fstat(f.fileno()).st_size
        if size is not None and n != size:
            return n, ""
        h = hashlib.sha256()
        for block in iter(functools.partial(f.read, 1 << 20), b""):
            h.update(block)
    return n, h.hexdigest()


def mismatch(library: Path, record: object) -> str | None:
    """Why ``library`` is not the file of ``record`` ({"size", "sha256"}); None when it is."""
    if not isinstance(record, dict):
        return "its record is not a JSON object"
    size, sha256 = record.get("size"), record.get("sha256")
    if type(size) is not int or not isinstance(sha256, str) or not _SHA256.fullmatch(sha256):
        return "its record has no integer size and hexadecimal sha256"
    try:
        if not stat.S_ISREG(library.stat().st_mode):
            return "not a regular file"
        n, actual = digest(library, size)
    except FileNotFoundError:
        return MISSING
    except OSError as exc:
        return f"unreadable: {exc.strerror}"
    if n != size:
        return f"{n} bytes where its build had {size}"
    return None if actual == sha256 else "its SHA-256 is not its build's"


def record_problem(library: Path) -> str | None:
    """Why ``library`` cannot be trusted by its record: :data:`MISSING`, :data:`NO_RECORD`
    (built before records existed) or damage; None when it matches.
    """
    if not os.path.lexists(library):
        return MISSING
    try:
        text = record_path(library).read_text()
    except FileNotFoundError:
        return NO_RECORD
    except (OSError, UnicodeDecodeError):
        return "its record is unreadable"
    try:
        record = json.loads(text)
    except ValueError:
        return "its record is not JSON"
    return mismatch(library, record)
