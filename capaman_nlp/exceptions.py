"""Exception hierarchy of capaman_nlp.

Every exception carries the data that explains it, so a caller (or the CLI) can
print one precise line: which key of the problem, which value, what is wrong.
"""

from __future__ import annotations

from typing import Any

#: At most this many characters of a value are quoted in a message (a value may be huge).
QUOTE_LIMIT = 200


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)``, cut to ``limit`` characters (with the original length said)."""
    try:
        text = repr(value)
    except RecursionError:  # a structure too deep to print
        return "<a value nested too deeply to print>"
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


class CapamanError(Exception):
    """Base class of every error raised on purpose by capaman_nlp."""


class ProblemError(CapamanError, ValueError):
    """A problem file or a problem value is invalid.

    Attributes:
        key: dotted key of the offending entry, e.g. ``"geometry.b"`` or
            ``"limits.alpha_deg.1"``; ``"<file>"`` for file-level errors.
        value: the offending value as read (or the path, for file errors).
        reason: what is wrong with it, in a few words.
    """

    def __init__(self, key: str, value: Any, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{key} = {quote(value)}: {reason}")

    def __reduce__(self) -> tuple[Any, ...]:
        # rebuilt from (key, value, reason), so it crosses process boundaries (sweep workers)
        return (type(self), (self.key, self.value, self.reason))


class OutputError(ProblemError):
    """An output folder that may not be written (it would destroy something else).

    ``key`` is the option or field that named it (``--out``, ``name``), ``value`` the path.
    """


class UnreachablePoseError(ProblemError):
    """Crank angles for which the direct kinematics has no real solution."""


class InverseKinematicsError(UnreachablePoseError):
    """A platform target P [m] that no admissible crank angles reach (model/inverse.py).

    The model layer knows no problem keys, so ``key`` is ``"P"``; the problem layer
    re-raises with the dotted key of the target (``problem/targets.py``).

    Attributes:
        target: the target P (3,) [m] as a list.
        kind: ``"height"`` (above the reachable height b + h), ``"unreachable"`` (no real
            solution found), ``"alpha_limits"`` or ``"stroke"`` (a solution exists but
            leaves that limit).
        alpha: the solution found [rad] for the two limit kinds, else None.
    """

    def __init__(self, target: Any, reason: str, kind: str, alpha: Any = None) -> None:
        self.target = [float(x) for x in target]
        self.kind = kind
        self.alpha = None if alpha is None else [float(x) for x in alpha]
        super().__init__("P", self.target, reason)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle by the constructor's arguments (worker processes send it back)."""
        return (type(self), (self.target, self.reason, self.kind, self.alpha))


class SolverError(CapamanError, RuntimeError):
    """The solver could not be run at all (not raised for a merely infeasible problem).

    Attributes:
        status: short status string, e.g. ``"build_failed"``.
    """

    def __init__(self, status: str, message: str) -> None:
        self.status = status
        self.message = message
        super().__init__(f"{status}: {message}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.status, self.message))
