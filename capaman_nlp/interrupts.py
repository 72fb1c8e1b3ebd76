"""Signals that a C call may swallow, remembered so that long loops raise them again.

The CLI turns Ctrl-C and SIGTERM into exceptions raised in the main thread. When one
lands while CasADi runs C code that checks for signals itself (a threaded map of the GA's
batch, for example), the exception can be consumed there and the loop would go on: a
100 000-generation GA then ran to its end under a heavy load. The CLI's handlers
:func:`remember` the exception before raising it; the GA's generation loop and the sweep's
point loop call :func:`raise_pending`, which raises it (once) if it never surfaced.
"""

from __future__ import annotations

_PENDING: list[BaseException] = []


def remember(exc: BaseException) -> None:
    """Record ``exc`` (the handler's exception) until :func:`raise_pending` or :func:`clear`."""
    _PENDING.append(exc)


def clear() -> None:
    """Forget every remembered signal (the CLI, when a command ends)."""
    _PENDING.clear()


def raise_pending() -> None:
    """Raise the first remembered signal's exception, if any, and forget them."""
    if _PENDING:
        exc = _PENDING[0]
        _PENDING.clear()
        raise exc
