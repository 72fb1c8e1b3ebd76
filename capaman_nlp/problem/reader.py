"""Reading problems: plain data or a YAML file mapped onto a validated :class:`Problem`.

A problem file (see ``problems/*.yaml`` and docs/problem-files.md) is read with
:func:`.yaml_safe.read_yaml` (``yaml.safe_load`` within limits: 256 KiB, 20 000 values,
32 aliases, 24 levels, no key twice in a mapping) and mapped onto the dataclasses of
:mod:`.problem`; unknown keys are errors.
"""

from __future__ import annotations

from pathlib import Path

from ..exceptions import ProblemError
from .problem import Problem, problem_from_dict
from .yaml_safe import read_yaml


def installed_problems() -> dict[str, Path]:
    """The example problems installed with the package, by name (file stem)."""
    folder = Path(__file__).resolve().parents[1] / "problem_files"
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))} if folder.is_dir() else {}


def find_problem(name_or_path: str | Path) -> Path:
    """A problem file: ``name_or_path`` itself when it exists, else an installed problem of
    that name (``capaman_prototype`` or ``capaman_prototype.yaml``), from any directory.
    """
    p = Path(name_or_path)
    if p.exists() or p.parent != Path("."):
        return p
    known = installed_problems()
    stem = p.name[:-5] if p.name.endswith(".yaml") else p.name
    if stem in known:
        return known[stem]
    raise ProblemError(
        "<file>", str(p), f"is neither a file nor an installed problem ({', '.join(known)})"
    )


def load_problem(path: str | Path) -> Problem:
    """Read and validate a YAML problem file (within the limits of :mod:`.yaml_safe`), given
    as a path or as the name of an installed problem (see :func:`installed_problems`).

    Raises:
        ProblemError: with ``key="<file>"`` for a missing, empty, oversized, non-regular
            or non-YAML file or one that is not a mapping; with the dotted key (and the
            file as the value) for a key given twice; otherwise with the offending
            dotted key and value.
    """
    p = find_problem(path)
    data = read_yaml(p)
    if data is None:
        raise ProblemError("<file>", str(p), "is empty")
    if not isinstance(data, dict):
        raise ProblemError("<file>", str(p), f"must hold a mapping, not a {type(data).__name__}")
    problem = problem_from_dict(data)
    check_file_rules(problem)
    return problem


def check_file_rules(problem: Problem) -> None:
    """Rules for a problem as a user writes it (not for the points a study derives from it).

    T0 must lie within ``limits.time``: it is the initial trajectory's duration and the
    normaliser of Tt in f (a T0 of 1e-4 s made f = 438857 look optimal). A study may still
    tighten the time bound below T0 (an epsilon front does), keeping T0 as the reference.
    """
    t0, (tmin, tmax) = problem.trajectory.initial_time, problem.limits.time
    if not tmin <= t0 <= tmax:
        raise ProblemError(
            "trajectory.initial_time", t0, f"outside limits.time = [{tmin:g}, {tmax:g}] s"
        )
