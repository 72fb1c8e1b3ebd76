"""Writing result folders: strict JSON, the manifest and atomic replacement of a folder."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import OutputError
from .safety import MANIFEST, MANIFEST_FORMAT, MARKERS, check_target, clean_stale

#: Kind of result (command) of each marker file.
KINDS = {marker: kind for kind, marker in MARKERS.items()}


def finite_or_none(obj: Any) -> Any:
    """``obj`` with every non-finite float (nan, inf) replaced by None: strict JSON."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, np.generic):
        return finite_or_none(obj.item())
    if isinstance(obj, np.ndarray):
        return finite_or_none(obj.tolist())
    return obj


def dump_json(data: Any) -> str:
    """Strict JSON text (no NaN or Infinity tokens: missing values are null)."""
    return json.dumps(finite_or_none(data), indent=1, allow_nan=False) + "\n"


def listing(folder: Path) -> tuple[list[str], list[str]]:
    """The files and the folders under ``folder``, as sorted relative POSIX paths, its
    manifest left out.

    Raises:
        RuntimeError: it holds something else (a symbolic link, a pipe): a result folder never does.
    """
    files: list[str] = []
    folders: list[str] = []
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if path.is_symlink() or not (path.is_dir() or path.is_file()):
            raise RuntimeError(f"a result folder holds only files and folders, not {rel}")
        if rel != MANIFEST:
            (folders if path.is_dir() else files).append(rel)
    return files, folders


def write_manifest(folder: Path, marker: str) -> None:
    """Write ``folder``'s manifest (:data:`~.safety.MANIFEST`): the kind of result, its
    ``marker`` file, the program's version and every file and folder it holds, so that a
    later run replaces it only if nothing else was put there (:func:`~.safety.check_target`).
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        program = f"capaman_nlp {version('capaman_nlp')}"
    except PackageNotFoundError:  # run from a source tree that is not installed
        program = "capaman_nlp"
    files, folders = listing(folder)
    (folder / MANIFEST).write_text(
        dump_json(
            {
                "format": MANIFEST_FORMAT,
                "version": 1,
                "kind": KINDS.get(marker),
                "marker": marker,
                "program": program,
                "files": files,
                "folders": folders,
            }
        )
    )


@contextmanager
def atomic_dir(
    target: str | Path, marker: str = MARKERS["solve"], *, reading: str | Path | None = None
) -> Iterator[Path]:
    """Yield a fresh temporary folder that replaces ``target`` when the block succeeds.

    ``target`` must pass :func:`~.safety.check_target` for a result folder whose
    ``marker`` file the block writes; the folder's manifest is written last, and
    ``target`` is checked again just before it is replaced. On an exception (a signal
    included, once it is turned into one) the temporary folder is removed and ``target``
    is left untouched.
    """
    raw = str(target)
    target = check_target(target, marker, reading=reading)
    pid = os.getpid()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(target.parent)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{pid}-", dir=target.parent))
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; results are for everyone to read
    except OSError as exc:
        raise OutputError("--out", raw, f"cannot be written ({exc.strerror or exc})") from None
    old: Path | None = None
    try:
        yield tmp
        if not (tmp / marker).is_file():
            raise RuntimeError(f"a result folder must hold {marker}")
        write_manifest(tmp, marker)
        if target.exists() or target.is_symlink():
            check_target(
                target, marker, reading=reading
            )  # nothing of anyone else's put there meanwhile
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-{pid}-", dir=target.parent))
            os.rename(target, old / "d")
        os.rename(tmp, target)
    except BaseException:
        if old is not None and (old / "d").exists() and not target.exists():
            os.rename(old / "d", target)  # interrupted between the two renames
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextmanager
def output_lock(target: Path, key: str = "--out") -> Iterator[None]:
    """Hold ``target``'s lock (``.NAME.lock`` beside it, an advisory ``flock``) while a long
    writer (a sweep) works: a second writer of the same folder is refused at once, naming
    the process that holds it, instead of finding its journal removed under it. The kernel
    releases the lock when the holder dies, so a stale lock file never blocks anyone.

    Raises:
        OutputError: naming ``key`` and the folder, when another process holds the lock.
    """
    import fcntl

    target.parent.mkdir(parents=True, exist_ok=True)
    path = target.parent / f".{target.name}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise OutputError(
                key,
                str(target),
                f"is being written by another run (process {holder}); "
                "wait for it to finish or choose another folder",
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield
        finally:
            os.unlink(path)  # still ours: we hold the lock
    finally:
        os.close(fd)
