"""What an output folder may be: never a user's own files.

A writing command replaces its output folder as a whole (:func:`~.output.atomic_dir`), so
the folder must be one it wrote before, or not exist. :func:`check_target` refuses, with
one :class:`~capaman_nlp.exceptions.OutputError`, anything else: an existing file, an
existing folder without the result's marker file (``solution.json`` for a solve, ...),
the filesystem root, the home directory, the current directory or any ancestor of it, a
repository root (a folder holding ``.git``), a mount point, a folder in a place that
cannot be written, and (for ``replay``) the result being read or a folder that holds it.

Temporary folders are named ``.NAME.tmp-PID-XXXX`` (and ``.NAME.old-PID-XXXX`` while a
previous result is being replaced); :func:`clean_stale` removes those of processes that
no longer run, and puts a previous result back if its writer died half-way through the
two renames.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

from ..exceptions import OutputError

#: Marker file of each kind of result folder.
MARKERS = {"solve": "solution.json", "sweep": "table.csv", "sensitivity": "sensitivity.json",
           "paper": "report.md", "replay": "replay.json", "export": "export.json"}
_TEMP = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)-[^/]+$")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:            # someone else's live process
        return True
    return True


def check_target(target: str | Path, marker: str, *, key: str = "--out",
                 reading: str | Path | None = None, probe: bool = False) -> Path:
    """The resolved ``target`` if a result folder with ``marker`` may be (re)written there.

    With ``probe``, a hidden empty folder is made and removed at once in the nearest
    existing parent, to learn before any work whether the place can be written at all.

    Raises:
        OutputError: naming ``key`` and the path, with the reason; nothing is touched.
    """
    raw = str(target)
    path = Path(target).expanduser().resolve()
    cwd = Path.cwd().resolve()
    home = Path.home().resolve()
    if path == Path(path.anchor):
        raise OutputError(key, raw, "is the filesystem root")
    if path == home:
        raise OutputError(key, raw, "is the home directory")
    if path == cwd or path in cwd.parents:
        raise OutputError(key, raw, "is the current directory or one of its parents")
    if reading is not None:
        src = Path(reading).expanduser().resolve()
        if path == src or path in src.parents:
            raise OutputError(key, raw, f"would replace the result being read ({src})")
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise OutputError(key, raw, "exists and is not a folder")
        if (path / ".git").exists():
            raise OutputError(key, raw, "is a repository root")
        if os.path.ismount(path):
            raise OutputError(key, raw, "is a mount point")
        if not (path / marker).is_file():
            raise OutputError(key, raw, f"exists and is not a previous result folder of this kind "
                              f"(it has no {marker}); choose a new folder or remove it yourself")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(key, raw, f"cannot be written ({parent} is not a writable folder)")
    if probe:                              # root passes os.access everywhere: try it
        try:
            os.rmdir(tempfile.mkdtemp(prefix=f".capaman-probe-{os.getpid()}-", dir=parent))
        except OSError as exc:
            raise OutputError(key, raw, f"cannot be written in {parent} ({exc.strerror or exc})") from None
    return path


def clean_stale(parent: Path) -> None:
    """Remove the temporary folders of dead writers in ``parent``; restore a previous result
    that a dead writer had moved aside (``.NAME.old-PID-*/d``) when ``NAME`` is missing.
    """
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for entry in entries:
        m = _TEMP.match(entry.name)
        if m is None or not entry.is_dir() or _alive(int(m["pid"])):
            continue
        if m["kind"] == "old" and (entry / "d").is_dir() and not (parent / m["name"]).exists():
            try:
                os.rename(entry / "d", parent / m["name"])
            except OSError:
                continue
        shutil.rmtree(entry, ignore_errors=True)
