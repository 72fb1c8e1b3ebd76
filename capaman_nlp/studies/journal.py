"""A sweep's journal: every finished point written at once, so an interrupted sweep resumes.

The journal of a study is the folder ``<out>.partial/``: ``study.json`` (the study's hash and
name) and ``points/<index>.json``, one row per finished point, written atomically. A row is
reused only when it is whole and the same point's (:func:`journaled`); a journal of another
study is never mixed in (:func:`journal_folder`).
"""

from __future__ import annotations

import json
import os
import shutil
import warnings
from pathlib import Path
from typing import Any

from ..exceptions import OutputError

METRICS = ("f", "E", "Tt", "J")


class JournalWarning(UserWarning):
    """A journaled point could not be read back and is solved again."""


#: What every journal row holds, and what a row that solved holds besides.
ROW_KEYS = ("index", "point", "status", "ok", *METRICS, "iterations", "active", "wall_s", "start")
OK_KEYS = ("control_points_rad", "travel_time")


def journaled(
    path: Path, index: int, point: dict[str, Any], executed: bool = False
) -> dict[str, Any] | None:
    """The journal row of point ``index`` at ``path``, or None (with a
    :class:`JournalWarning`) when it is unreadable or not that point's: truncated JSON, a
    missing field, another point's values, a solved point of a study that ``executed`` its
    plans without its execution. The caller then solves the point again.
    """
    row = read_json(path)
    if is_row_of(row, index, point, executed):
        return row
    warnings.warn(
        f"the journal of point {index} ({path}) is damaged or not this point's: solving it again",
        JournalWarning,
        stacklevel=2,
    )
    return None


def is_row_of(
    row: dict[str, Any], index: int, point: dict[str, Any], executed: bool = False
) -> bool:
    """Whether ``row`` is a whole journal row of point ``index`` with values ``point``
    (and, for a study that ``executed`` its plans, with the execution of a solved point).
    """
    keys = ROW_KEYS + (OK_KEYS if row.get("ok") else ())
    ran = (
        not (executed and row.get("ok"))
        or isinstance(row.get("execution"), dict)
        or "execution_error" in row
    )
    return (
        bool(row)
        and all(k in row for k in keys)
        and row["index"] == index
        and row["point"] == json.loads(json.dumps(point))
        and ran
    )


def read_json(path: Path) -> dict[str, Any]:
    """A journal or study record; an unreadable one counts as another study's."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON at ``path`` in one rename (a reader never sees half a row)."""
    tmp = path.with_suffix(f".tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


def journal_folder(s: dict[str, Any], out: Path, reuse_finished: bool = True) -> Path:
    """The journal folder ``<out>.partial`` of this study: kept when it is this study's,
    started afresh otherwise (with the points of a finished run of the same study in
    ``out``, unless not ``reuse_finished``).
    """
    work = out.parent / f"{out.name}.partial"
    stamp = work / "study.json"
    if (work.exists() or work.is_symlink()) and not (work.is_dir() and stamp.is_file()):
        raise OutputError(
            "--out", str(work), "the sweep's journal folder exists and is not a sweep journal"
        )
    if not (stamp.exists() and read_json(stamp).get("hash") == s["hash"]):
        shutil.rmtree(work, ignore_errors=True)  # another study's journal: never mix its points
        (work / "points").mkdir(parents=True)
        write_json(stamp, {"hash": s["hash"], "name": s["name"]})
        done = out / "points"  # a finished run of this same study
        if (
            reuse_finished
            and (out / "study.json").exists()
            and read_json(out / "study.json").get("hash") == s["hash"]
        ):
            for f in done.glob("*.json"):
                shutil.copy2(f, work / "points" / f.name)
    return work


def count_done(work: Path) -> int:
    """How many points the journal ``work`` holds."""
    return sum(1 for _ in (work / "points").glob("*.json"))
