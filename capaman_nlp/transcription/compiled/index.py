"""Which library serves the current code: its name, and the index that remembers it.

A library is named ``capaman_node_MODEL[-hess]-KEY.so``, KEY the first 16 hex digits of
the SHA-256 of its first-order C source, the CasADi version and :data:`.compiler.CFLAGS`
(for the second-order library also :data:`.compiler.HESSIAN_CFLAGS`): other code or other
flags build another library. The first-order code fixes the graph, hence its derivatives,
for one CasADi version.

Learning that name means generating the C (0.08 s of every run), so an index file
``capaman_node_MODEL[-hess].index-KEY``, KEY a hash of the text of :data:`GRAPH_SOURCES`,
the CasADi version and both sets of flags, names the library of the current code and
repeats its record (:mod:`.checksums`): a warm run loads it without generating C. A stale
index (unreadable, of the wrong types, naming a library that is missing or differs from
it) is passed over; the library is then found by its name and checked against its own
record.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import casadi as ca

# the module, not its names: the flags are read when a library is named (tests set them)
import capaman_nlp.transcription.compiled.compiler as compiler

from .cache import cache_dir, write_atomically
from .checksums import mismatch, record_path
from .codegen import generate_c, node_y_function

#: Modules whose text fixes :func:`library_path`'s answer (the per-node graph, its C and
#: the naming): an index keyed by their hash finds the library without generating C.
GRAPH_SOURCES = (
    "model/machine.py",
    "model/kinematics.py",
    "model/dynamics.py",
    "transcription/nodes.py",
    "transcription/compiled/codegen.py",
    "transcription/compiled/index.py",
)

_LIBRARY_NAME = re.compile(r"capaman_node_[A-Za-z0-9_]+(-hess)?-[0-9a-f]{16}\.so")


def library_path(model: str, second_order: bool = False) -> tuple[Path, str]:
    """(cache path of the library, first-order C source) for ``model``; the name carries
    the code hash (and, for the second-order library, the flags of both units).
    """
    fun = node_y_function(model)
    code = generate_c(fun.name(), [fun, fun.jacobian()])
    parts = [code, ca.CasadiMeta.version(), " ".join(compiler.CFLAGS)]
    if second_order:
        parts += ["adj1, jac_adj1", " ".join(compiler.HESSIAN_CFLAGS)]
    key = hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]
    return cache_dir() / f"{fun.name()}{'-hess' if second_order else ''}-{key}.so", code


def index_path(model: str, second_order: bool) -> Path:
    """Where the cache remembers which library the current source of the graph compiles to."""
    root = Path(__file__).resolve().parents[2]  # the package capaman_nlp
    flags = [ca.CasadiMeta.version(), " ".join(compiler.CFLAGS), " ".join(compiler.HESSIAN_CFLAGS)]
    h = hashlib.sha256("\n".join(flags).encode())
    for rel in GRAPH_SOURCES:
        h.update((root / rel).read_bytes())
    return (
        cache_dir()
        / f"capaman_node_{model}{'-hess' if second_order else ''}.index-{h.hexdigest()[:16]}"
    )


def cached_library(model: str, second_order: bool) -> Path | None:
    """The library of the current source from the index, without generating C; None if the
    index is missing, unreadable or does not match the library it names.
    """
    try:
        entry = json.loads(index_path(model, second_order).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    name = entry.get("library") if isinstance(entry, dict) else None
    if not isinstance(name, str) or not _LIBRARY_NAME.fullmatch(name):
        return None
    path = cache_dir() / name
    return path if mismatch(path, entry) is None else None


def remember(model: str, second_order: bool, path: Path) -> None:
    """Write the index entry of ``path`` with its record (atomically; losing the race is
    harmless).
    """
    try:
        record = json.loads(record_path(path).read_text())
        entry = {"library": path.name, "size": record["size"], "sha256": record["sha256"]}
        write_atomically(index_path(model, second_order), json.dumps(entry))
    except (OSError, ValueError, KeyError, TypeError):
        return
