"""What an output folder may be: never a user's own files.

A writing command replaces its output folder as a whole (:func:`~.output.atomic_dir`), so
the folder must be one it wrote before, or not exist. Every result folder holds a hidden
manifest, ``.capaman-manifest.json``, listing each file and folder a run wrote there and
the kind of result (its marker file: ``solution.json`` for a solve, ``table.csv`` for a
sweep, ...); a folder is replaced only if everything in it is listed there (or is itself
such a result folder, as ``RESULT/replay/``). :func:`check_target` refuses, with one
:class:`~capaman_nlp.exceptions.OutputError`, anything else: an existing file, a symbolic
link, an existing folder without a readable manifest, of another kind, holding anything its
manifest does not list or any symbolic link, the filesystem root, the home directory, the
current directory or any ancestor of it, a repository root (a folder holding ``.git``), a
mount point, a folder in a place that cannot be written, and (for ``replay``) the result
being read or a folder that holds it.

Temporary folders are named ``.NAME.tmp-PID-XXXX`` (and ``.NAME.old-PID-XXXX`` while a
previous result is being replaced); :func:`clean_stale` removes those of processes that
no longer run, and puts a previous result back if its writer died half-way through the
two renames.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any

from ..exceptions import OutputError, quote

#: Marker file of each kind of result folder.
MARKERS = {
    "solve": "solution.json",
    "sweep": "table.csv",
    "sensitivity": "sensitivity.json",
    "paper": "report.md",
    "replay": "replay.json",
    "export": "export.json",
}
#: Hidden file of every result folder: what a run wrote there (:func:`~.output.write_manifest`).
MANIFEST = ".capaman-manifest.json"
MANIFEST_FORMAT = "capaman-result-manifest"
#: [bytes] a longer manifest is not read (a sweep of 100 000 points lists about 3 MB).
MANIFEST_LIMIT = 64 * 2**20
_TEMP = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)-[^/]+$")
_SHOWN = 3  # unexpected entries named in a refusal


class _NotOurs(Exception):
    """Why a folder is not a result folder this program may replace (a reason for OutputError)."""


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def check_target(
    target: str | Path,
    marker: str,
    *,
    key: str = "--out",
    reading: str | Path | None = None,
    probe: bool = False,
) -> Path:
    """The resolved ``target`` if a result folder with ``marker`` may be (re)written there.

    With ``probe``, a hidden empty folder is made and removed at once in the nearest
    existing parent, to learn before any work whether the place can be written at all.

    Raises:
        OutputError: naming ``key`` and the path, with the reason; nothing is touched.
    """
    raw = str(target)
    given = Path(os.path.abspath(Path(target).expanduser()))
    path = given.resolve()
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
    if given.is_symlink():
        raise OutputError(key, raw, "is a symbolic link; give the folder itself, or a new one")
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise OutputError(key, raw, "exists and is not a folder")
        if (path / ".git").exists():
            raise OutputError(key, raw, "is a repository root")
        if os.path.ismount(path):
            raise OutputError(key, raw, "is a mount point")
        try:
            _check_result(path, marker)
        except _NotOurs as exc:
            raise OutputError(key, raw, f"exists and {exc}") from None
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(key, raw, f"cannot be written ({parent} is not a writable folder)")
    if probe:  # root passes os.access everywhere: try it
        try:
            os.rmdir(tempfile.mkdtemp(prefix=f".capaman-probe-{os.getpid()}-", dir=parent))
        except OSError as exc:
            raise OutputError(
                key, raw, f"cannot be written in {parent} ({exc.strerror or exc})"
            ) from None
    return path


def _check_result(folder: Path, marker: str | None) -> None:
    """Return if ``folder`` holds only what runs of this program wrote there, by its
    manifest, and is a result of ``marker``'s kind (any kind for None).

    Raises:
        _NotOurs: the reason it is not (a sentence part after "exists and").
    """
    data = _read_manifest(folder)
    if data["marker"] not in MARKERS.values() or marker not in (None, data["marker"]):
        raise _NotOurs(
            f"is a result folder of another kind (its manifest says {quote(data['marker'], 40)}, "
            f"not {marker}); choose a new folder or remove it yourself"
        )
    foreign: list[str] = []
    _walk(folder, "", set(data["files"]), set(data["folders"]), foreign)
    if foreign:
        names = ", ".join(quote(name, 60) for name in foreign[:_SHOWN])
        more = f" and {len(foreign) - _SHOWN} more" if len(foreign) > _SHOWN else ""
        one = len(foreign) == 1
        raise _NotOurs(
            f"holds {len(foreign)} entr{'y' if one else 'ies'} that no run of this program wrote "
            f"there (not in its {MANIFEST}): {names}{more}; move {'it' if one else 'them'} away "
            f"or choose a new folder"
        )
    if not (folder / data["marker"]).is_file():
        raise _NotOurs(
            f"is not a previous result folder (it has no {data['marker']}); "
            f"choose a new folder or remove it yourself"
        )


def _read_manifest(folder: Path) -> dict[str, Any]:
    """The manifest of ``folder``: ``marker`` a str, ``files`` and ``folders`` lists of str.

    Raises:
        _NotOurs: there is none, or it cannot be read, is too long, is not JSON or not a manifest.
    """
    path = folder / MANIFEST
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        raise _NotOurs(
            f"is not a previous result folder of this program (it has no {MANIFEST} "
            f"listing what a run wrote there); choose a new folder or remove it yourself"
        ) from None
    except OSError as exc:
        raise _NotOurs(f"its {MANIFEST} cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise _NotOurs(
            f"its {MANIFEST} is not a plain file; choose a new folder or remove it yourself"
        )
    if st.st_size > MANIFEST_LIMIT:
        raise _NotOurs(
            f"its {MANIFEST} is too long ({st.st_size} bytes > {MANIFEST_LIMIT}); "
            f"choose a new folder or remove it yourself"
        )
    try:
        fd = os.open(
            path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
        )
        with os.fdopen(fd, "rb") as fh:
            data = json.loads(fh.read(MANIFEST_LIMIT + 1).decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        data = None
    lists = isinstance(data, dict) and all(
        isinstance(data.get(k), list) and all(isinstance(p, str) for p in data[k])
        for k in ("files", "folders")
    )
    if not (
        lists
        and isinstance(data, dict)
        and data.get("format") == MANIFEST_FORMAT
        and isinstance(data.get("marker"), str)
    ):
        raise _NotOurs(
            f"its {MANIFEST} is not a valid manifest (corrupt or edited); "
            f"choose a new folder or remove it yourself"
        )
    return data


def _walk(
    folder: Path, prefix: str, files: set[str], folders: set[str], foreign: list[str]
) -> None:
    """Append to ``foreign`` what under ``folder`` (``prefix`` its path in the result) is not
    listed in ``files``/``folders``, nor a result folder of its own, nor a dead writer's
    temporary folder.

    Raises:
        _NotOurs: a symbolic link anywhere, or a folder that cannot be read.
    """
    try:
        with os.scandir(folder) as it:
            entries = sorted(it, key=lambda e: e.name)
    except OSError as exc:
        raise _NotOurs(
            f"cannot be read ({quote(prefix or '.', 60)}: {exc.strerror or exc})"
        ) from None
    for e in entries:
        rel = prefix + e.name
        if e.is_symlink():
            raise _NotOurs(
                f"holds a symbolic link ({quote(rel, 60)}), which this program never writes; "
                f"choose a new folder or remove it yourself"
            )
        if rel == MANIFEST:
            continue
        if e.is_dir(follow_symlinks=False):
            if rel in folders:
                _walk(Path(e.path), rel + "/", files, folders, foreign)
                continue
            if _own_leftover(Path(e.path)):
                continue
            rel += "/"
        elif e.is_file(follow_symlinks=False) and rel in files:
            continue
        foreign.append(rel)


def _own_leftover(folder: Path) -> bool:
    """Whether ``folder`` is a result folder of its own (``RESULT/replay/``) or the temporary
    folder of a writer that no longer runs (:func:`clean_stale` would remove it), without links.
    """
    m = _TEMP.match(folder.name)
    if m is not None and not _alive(int(m["pid"])):
        try:
            return not any(p.is_symlink() for p in [folder, *folder.rglob("*")])
        except OSError:
            return False
    try:
        _check_result(folder, None)
    except _NotOurs:
        return False
    return True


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
