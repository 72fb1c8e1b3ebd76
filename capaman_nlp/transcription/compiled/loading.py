"""``compiled_node_function``: the compiled per-node function a run loads, or None.

The warm path: the index names the library of the current code (:mod:`.index`), the file
matches its record (:mod:`.checksums`), and ``casadi.external`` loads it, without
generating C (0.08 s a process). Otherwise the library is found by its name and checked
(:mod:`.validation`); a missing or damaged one is built now with ``wait``, else in the
background (:mod:`.background`) while this run uses the interpreted graph. Every way of
not having compiled derivatives says so in one :class:`.messages.CompileWarning`.
``CAPAMAN_NLP_COMPILE=0`` turns compiling off.
"""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca

from .background import build_in_background
from .builder import build_library
from .cache import clean_stale
from .checksums import MISSING
from .compiler import find_compiler
from .index import cached_library, library_path, remember
from .messages import damaged, load_error, notice, one_line
from .validation import usable

_LOADED: dict[tuple[str, bool], ca.Function] = {}


def _load(model: str, path: Path) -> ca.Function:
    """``casadi.external`` of the library, with the loader's reason in one line on failure."""
    try:
        return ca.external(f"capaman_node_{model}", str(path))
    except RuntimeError as exc:
        raise OSError(f"{path.name} does not load: {load_error(str(exc), path)}") from None


def compiled_node_function(
    model: str, wait: bool = False, second_order: bool = False
) -> ca.Function | None:
    """The compiled per-node function (with its Jacobian; with ``second_order``, also the
    Hessian of its weighted outputs) of ``model``, or None.

    With the library in the cache (and matching its record) it is loaded at once. Without
    it, or when it is damaged (then removed), ``wait`` builds it now (about 2 s, 5 s with
    second order: ``python -m capaman_nlp compile``, the tests); otherwise both libraries
    are built in a background process and this run uses the interpreted graph, so a first
    run on an empty cache is no slower than an interpreted one. None, with one
    :class:`.messages.CompileWarning`, when compiling is off or impossible here.
    """
    if (model, second_order) in _LOADED:
        return _LOADED[(model, second_order)]
    if os.environ.get("CAPAMAN_NLP_COMPILE", "1") == "0":
        return None
    try:
        path = cached_library(model, second_order)
        if path is None:
            path = library_path(model, second_order)[0]
            problem = usable(path, model, second_order)
            if problem is not None:
                clean_stale(path.parent)
                find_compiler()
                if not wait:
                    started = build_in_background(model, path)
                    if problem != MISSING:
                        notice(
                            f"damaged-{path.name}",
                            f"{damaged(path, problem)}; rebuilding it in the "
                            "background, this run uses the interpreted graph",
                        )
                    elif started:
                        notice(
                            f"bg-{model}",
                            f"compiling the {model} model's derivatives in the background "
                            "(about 5 s, once); this run uses the interpreted graph",
                        )
                    return None
                if problem != MISSING:
                    notice(f"damaged-{path.name}", f"{damaged(path, problem)}; rebuilding it")
                path, _ = build_library(model, second_order)
            remember(model, second_order, path)
        fun = _load(model, path)
    except (OSError, RuntimeError) as exc:
        notice(
            f"off-{model}",
            f"compiled derivatives unavailable ({one_line(str(exc))}); using the interpreted graph",
        )
        return None
    _LOADED[(model, second_order)] = fun
    return fun


def loaded_node_function(model: str) -> ca.Function | None:
    """The compiled per-node function of ``model`` when this process has it or the cache
    holds it for the current code (loaded then), else None: never a build, never a
    warning. For numeric evaluations that are as right interpreted (the fine-grid check),
    only faster compiled.
    """
    if (model, False) in _LOADED:
        return _LOADED[(model, False)]
    if os.environ.get("CAPAMAN_NLP_COMPILE", "1") == "0":
        return None
    path = cached_library(model, False)
    if path is None:
        return None
    try:
        fun = _load(model, path)
    except OSError:
        return None
    _LOADED[(model, False)] = fun
    return fun
