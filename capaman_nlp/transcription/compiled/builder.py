"""``build_library``: a library of the current code in the cache, built if it is missing
or damaged (what ``python -m capaman_nlp compile`` and the background build run).

A build works in a private folder of the cache (:func:`.cache.temp_name`): the C units
are written and compiled there (:mod:`.compiler`), the library's record is written beside
it (:mod:`.checksums`), and then, under the lock of the cache folder, the record and the
library are renamed into place, the record first, so that a library never lacks one. A
concurrent build that installed the same library meanwhile wins; the folder is removed on
the way out, also when the build is interrupted.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

# the module, not its names: the flags are read when a library is built (tests set them)
import capaman_nlp.transcription.compiled.compiler as compiler

from .background import marker_path
from .cache import clean_stale, locked, temp_name
from .checksums import MISSING, digest, record_path, record_problem, record_text
from .codegen import generate_c, hessian_functions, node_y_function
from .index import library_path
from .messages import damaged, notice
from .validation import usable


def build_library(model: str, second_order: bool | None = None) -> tuple[Path, bool]:
    """The compiled library of ``model``, built if missing or damaged (one
    :class:`.messages.CompileWarning` says which); (path, built now). With ``second_order``
    None (``python -m capaman_nlp compile``) both libraries are built, the marker of a
    background build is removed, and the first-order library is returned.
    """
    if second_order is None:
        try:
            first = build_library(model, False)
            second = build_library(model, True)
        finally:
            marker_path(model).unlink(missing_ok=True)
        return first[0], first[1] or second[1]
    path, code = library_path(model, second_order)
    clean_stale(path.parent)
    problem = usable(path, model, second_order)
    if problem is None:
        return path, False
    if problem != MISSING:
        notice(f"damaged-{path.name}", f"{damaged(path, problem)}; rebuilding it")
    _build(model, second_order, path, code)
    return path, True


def _units(model: str, second_order: bool, code: str) -> list[compiler.Unit]:
    """The C units of a library: the first-order ``code`` at CFLAGS, and with
    ``second_order`` the Hessian unit at HESSIAN_CFLAGS.
    """
    fun = node_y_function(model)
    units = [(f"{fun.name()}.c", code, compiler.CFLAGS)]
    if second_order:
        hessian = generate_c(f"hess_{fun.name()}", hessian_functions(fun))
        units.append((f"hess_{fun.name()}.c", hessian, compiler.HESSIAN_CFLAGS))
    return units


def _build(model: str, second_order: bool, path: Path, code: str) -> None:
    """Compile the library ``path`` (first-order C ``code``) in a private folder of the
    cache and install it with its record, unless a concurrent build did meanwhile.
    """
    cc = compiler.find_compiler()
    root = path.parent
    root.mkdir(parents=True, exist_ok=True)
    work = root / temp_name(path.stem)
    work.mkdir()
    try:
        lib = compiler.compile_library(
            cc, _units(model, second_order, code), work
        )  # it runs in ``work``
        record = work / "record.json"
        record.write_text(record_text(*digest(lib)))
        with locked(root):
            if record_problem(path) is not None:  # else a concurrent build installed it meanwhile
                os.replace(record, record_path(path))  # the record first: a library never lacks one
                os.replace(lib, path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
