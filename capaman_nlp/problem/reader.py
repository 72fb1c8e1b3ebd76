"""Reading problems: plain data or a YAML file mapped onto a validated :class:`Problem`.

A problem file (see ``problems/*.yaml`` and the README's reference) is read with
``yaml.safe_load`` and mapped onto the dataclasses of :mod:`.schema`; unknown keys are
errors.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from ..exceptions import ProblemError
from .schema import Problem, problem_from_dict


def load_problem(path: str | Path) -> Problem:
    """Read and validate a YAML problem file.

    Raises:
        ProblemError: with ``key="<file>"`` for a missing, empty or non-YAML file or one
            that is not a mapping; otherwise with the offending dotted key and value.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError("<file>", str(p), f"cannot be read ({exc.__class__.__name__})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ProblemError("<file>", str(p), f"is not valid YAML{where}") from None
    if data is None:
        raise ProblemError("<file>", str(p), "is empty")
    if not isinstance(data, dict):
        raise ProblemError("<file>", str(p), f"must hold a mapping, not a {type(data).__name__}")
    return problem_from_dict(data)
