"""Validators of problem values: each returns the clean value or raises one
:class:`~capaman_nlp.exceptions.ProblemError` naming the dotted key and the value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..exceptions import ProblemError


def number(
    key: str,
    value: Any,
    *,
    positive: bool = False,
    nonneg: bool = False,
    low: float | None = None,
    high: float | None = None,
    unit: str = "",
) -> float:
    """A finite real number (bools are rejected: YAML ``yes`` is not a length), optionally
    > 0, >= 0, and within [low, high] (physically meaningful bounds, said with ``unit``).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError(key, value, "must be a number")
    x = float(value)
    if not math.isfinite(x):
        raise ProblemError(key, value, "must be finite")
    if positive and x <= 0.0:
        raise ProblemError(key, value, "must be > 0")
    if nonneg and x < 0.0:
        raise ProblemError(key, value, "must be >= 0")
    u = f" {unit}" if unit else ""
    if low is not None and x < low:
        raise ProblemError(key, value, f"must be >= {low:g}{u}")
    if high is not None and x > high:
        raise ProblemError(key, value, f"must be <= {high:g}{u}")
    return x


def integer(key: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    """An integer in [minimum, maximum] (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ProblemError(key, value, "must be an integer")
    if value < minimum:
        raise ProblemError(key, value, f"must be >= {minimum}")
    if maximum is not None and value > maximum:
        raise ProblemError(key, value, f"must be <= {maximum}")
    return int(value)


def vector(key: str, value: Any, length: int, **kw: Any) -> tuple[float, ...]:
    """A list of ``length`` numbers, each checked as :func:`number`."""
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ProblemError(key, value, f"must be a list of {length} numbers")
    return tuple(number(f"{key}.{i}", v, **kw) for i, v in enumerate(value))


def interval(key: str, value: Any, **kw: Any) -> tuple[float, float]:
    """A pair [lo, hi] of finite numbers with lo < hi."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ProblemError(key, value, "must be a pair [lo, hi]")
    return _ordered(key, value, *(number(f"{key}.{i}", v, **kw) for i, v in enumerate(value)))


def _ordered(key: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    if not lo < hi:
        raise ProblemError(key, value, "must satisfy lo < hi")
    return lo, hi


def bound(key: str, value: Any, *, side: int, **kw: Any) -> float:
    """One bound of a limit: ``None`` (YAML ``null``) or an infinity of the bound's own side
    (``.inf`` above, ``-.inf`` below, ``side`` = +1 or -1) leaves it open and gives that
    infinity; anything else is checked as :func:`number` with ``kw``.
    """
    if value is None or (isinstance(value, float) and math.isinf(value) and value * side > 0):
        return side * math.inf
    return number(key, value, **kw)


def interval_bounds(key: str, value: Any, **kw: Any) -> tuple[float, float]:
    """A pair [lo, hi] with lo < hi whose sides may be open (:func:`bound`); ``None`` for
    the whole pair opens both.
    """
    if value is None:
        return -math.inf, math.inf
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ProblemError(key, value, "must be a pair [lo, hi] (null or .inf for an open side)")
    return _ordered(
        key, value, *(bound(f"{key}.{i}", v, side=2 * i - 1, **kw) for i, v in enumerate(value))
    )


def magnitudes(key: str, value: Any, unit: str, **kw: Any) -> tuple[float, float, float] | None:
    """An optional positive limit, for all legs (a number) or per leg (three numbers, each
    ``null`` or ``.inf`` to leave that leg unlimited); ``kw`` as for :func:`number`.
    """
    if value is None:
        return None
    if isinstance(value, (list, tuple)):
        if len(value) != 3:
            raise ProblemError(key, value, f"must be one number or three (one per leg) in {unit}")
        v = tuple(
            bound(f"{key}.{i}", x, side=1, positive=True, unit=unit, **kw)
            for i, x in enumerate(value)
        )
        return (v[0], v[1], v[2])
    x = bound(key, value, side=1, positive=True, unit=unit, **kw)
    return (x, x, x)


def mapping(
    key: str, value: Any, allowed: Sequence[str], required: Sequence[str]
) -> dict[str, Any]:
    """A mapping with only ``allowed`` keys and every ``required`` one."""
    if not isinstance(value, Mapping):
        raise ProblemError(key, value, "must be a mapping")
    for k in value:
        if k not in allowed:
            name = f"{key}.{k}" if key else str(k)
            raise ProblemError(name, value[k], f"unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in value:
            name = f"{key}.{k}" if key else k
            raise ProblemError(name, None, "missing required key")
    return dict(value)


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``data[a][b][i] = value`` for ``dotted = "a.b.i"`` (integer parts index lists).

    Raises:
        ProblemError: when the path does not exist in ``data``.
    """
    parts = dotted.split(".")
    node: Any = data

    def index(p: str) -> int:
        if not p.isdigit():  # "-1" would count from the end of the list
            raise ValueError(p)
        return int(p)

    try:
        for p in parts[:-1]:
            node = node[index(p)] if isinstance(node, list) else node[p]
        last = parts[-1]
        if isinstance(node, list):
            node[index(last)] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise TypeError
    except (KeyError, IndexError, ValueError, TypeError):
        raise ProblemError(dotted, value, "no such problem key") from None


def file_name(key: str, value: Any) -> str:
    """A plain file name (it names an output folder): a non-empty string without path
    separators, NUL, surrounding blanks or a leading dot (so never ``.`` or ``..``).
    """
    if not isinstance(value, str) or not value.strip():
        raise ProblemError(key, value, "must be a non-empty string")
    if value.startswith(".") or any(c in value for c in "/\\\0") or value.strip() != value:
        raise ProblemError(
            key, value, "must be a plain file name (no path separators, no leading dot)"
        )
    if len(value) > 200:
        raise ProblemError(key, value, "must be at most 200 characters")
    return value
