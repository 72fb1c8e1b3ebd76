"""A CasADi function of one state, evaluated numerically on N states (columns) at once.

Called with (k, N) arrays where it takes (k, 1), a CasADi ``Function`` maps itself over
the columns, converts every input to a ``DM`` and every output back through a list of
floats: a millisecond for a few hundred columns, most of it not the evaluation.
:func:`columnwise` instead evaluates maps of fixed widths, made once per function (of
:data:`CHUNK` columns and of the powers of two below it, so a call takes a few
evaluations and none in vain), on numpy buffers (``Function.buffer``): the same
per-column evaluation, so the same numbers bit for bit, several times faster.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import casadi as ca
import numpy as np

__all__ = ["CHUNK", "chunks", "columnwise"]

#: The widest map [columns]; a power of two. Maps are made of every power of two up to
#: it that a call needs (N = 283 takes 256, 16, 8, 2 and 1): ten at most per function.
CHUNK = 512


@lru_cache(maxsize=128)
def _mapped(fun: ca.Function, per_column: tuple[bool, ...], width: int) -> ca.Function:
    """``fun`` mapped over ``width`` columns of the inputs flagged ``per_column``; the
    other inputs are shared by all columns. Cached: the key holds ``fun``, so it stays alive
    and its identity is never reused by another function.
    """
    return fun.map(width, [not c for c in per_column], [False] * fun.n_out(), {})


@lru_cache(maxsize=32)
def _signature(fun: ca.Function) -> tuple[str, list[tuple[int, int, bool]], list[int]]:
    """(name, (rows, columns, dense) of each input, nonzeros of each output) of ``fun``."""
    ins = [
        (fun.size1_in(i), fun.size2_in(i), fun.sparsity_in(i).is_dense()) for i in range(fun.n_in())
    ]
    return fun.name(), ins, [fun.nnz_out(i) for i in range(fun.n_out())]


def _bind(setter: Callable[..., None], i: int, x: np.ndarray) -> None:
    """Bind the C-contiguous ``x`` as input or output ``i`` of a ``FunctionBuffer`` (the
    binding reads the size from the buffer; it refuses the ``size`` its stubs declare).
    """
    setter(i, x.data)


def chunks(n: int) -> list[tuple[int, int]]:
    """(start, width) of the maps that cover ``n`` columns: as many of :data:`CHUNK` as fit,
    then the binary digits of the rest, widest first (e.g. 1100 -> 512, 512, 64, 8, 4).
    """
    out, start = [], 0
    width = CHUNK
    while start < n:
        while width > n - start:
            width //= 2
        out.append((start, width))
        start += width
    return out


def columnwise(fun: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """``fun``'s outputs on N columns: each output i as (nnz_out(i), N), column j that of
    ``fun`` at the j-th columns of the inputs (a matrix output's nonzeros column-major).

    Args:
        fun: a CasADi Function whose inputs are dense column vectors (k_i, 1);
        args: one per input: (k_i, N) for an input that differs per column (the same N
            for all; N = 0 gives empty outputs), or (k_i,) for one that all columns share
            (e.g. the machine's parameters).

    Raises:
        ValueError: for an argument whose shape fits neither, or N that differ.
        RuntimeError: when CasADi reports a failed evaluation.
    """
    name, shapes, out_nnz = _signature(fun)
    if len(args) != len(shapes):
        raise ValueError(f"{name} takes {len(shapes)} inputs, got {len(args)}")
    arrays = [np.asarray(a, dtype=float) for a in args]
    for i, (a, (rows, cols, dense)) in enumerate(zip(arrays, shapes)):
        if a.ndim not in (1, 2) or a.shape[0] != rows or cols != 1 or not dense:
            raise ValueError(
                f"input {i} of {name}: shape {a.shape} for an input {rows} x {cols}; need "
                f"({rows}, N) or ({rows},) with a dense column-vector input"
            )
    per_column = tuple(a.ndim == 2 for a in arrays)
    widths = {a.shape[1] for a in arrays if a.ndim == 2}
    if len(widths) != 1:
        raise ValueError(f"the per-column inputs of {name} need one N, got {widths}")
    n = widths.pop()
    # row j of an (N, k) C-ordered buffer is column j: the column-major nonzeros of a map
    ins = [np.ascontiguousarray(a.T if col else a) for a, col in zip(arrays, per_column)]
    outs = [np.empty((n, k)) for k in out_nnz]
    buffers: dict[int, tuple[ca.FunctionBuffer, Callable[[], None]]] = {}
    for start, width in chunks(n):
        if width not in buffers:  # this call's own (a buffer holds its work memory)
            buffers[width] = buf, run = _mapped(fun, per_column, width).buffer()
            for i, (x, col) in enumerate(zip(ins, per_column)):
                if not col:
                    _bind(buf.set_arg, i, x)
        buf, run = buffers[width]
        part = slice(start, start + width)
        for i, (x, col) in enumerate(zip(ins, per_column)):
            if col:
                _bind(buf.set_arg, i, x[part])
        for i, y in enumerate(outs):
            _bind(buf.set_res, i, y[part])
        run()
        if buf.ret() != 0:
            raise RuntimeError(f"{name}: evaluation failed (CasADi returned {buf.ret()})")
    return [np.ascontiguousarray(y.T) for y in outs]
