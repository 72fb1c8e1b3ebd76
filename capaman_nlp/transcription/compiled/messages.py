"""What a run is told about its compiled derivatives: one :class:`CompileWarning` per
cause and process, and errors cut to one line (not CasADi's 25-line load error).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

_WARNED: set[str] = set()


class CompileWarning(UserWarning):
    """Compiled derivatives are not available; the interpreted graph is used."""


def notice(key: str, text: str) -> None:
    """Warn ``text`` once per ``key`` in this process, at the caller of the caller
    (``compiled_node_function``'s or ``build_library``'s caller).
    """
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(text, CompileWarning, stacklevel=3)


def damaged(library: Path, problem: str) -> str:
    """The start of the warning about a damaged ``library`` (it has been removed)."""
    return f"the cached library {library.name} was damaged ({problem}) and is removed"


def one_line(text: str) -> str:
    """The first line of an error, without CasADi's ``.../file.cpp:335: `` prefix, at most
    200 characters.
    """
    line = next((ln.strip() for ln in text.splitlines() if ln.strip()), "")
    line = re.sub(r"^\S*\.(cpp|hpp|c|h):\d+:\s*", "", line)
    return line if len(line) <= 200 else line[:197] + "..."


def load_error(text: str, path: Path) -> str:
    """The dynamic loader's reason in CasADi's error of loading ``path`` (it lists every
    folder it searched, 25 lines), else the error's last line, in one line.
    """
    prefix = f"Error code: {path}: "
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    why = next((ln[len(prefix) :] for ln in lines if ln.startswith(prefix)), "")
    return one_line(why or (lines[-1] if lines else "?"))
