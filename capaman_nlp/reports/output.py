"""Writing result folders: strict JSON and atomic replacement of a folder."""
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
from .safety import MARKERS, check_target, clean_stale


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


@contextmanager
def atomic_dir(target: str | Path, marker: str = MARKERS["solve"], *,
               reading: str | Path | None = None) -> Iterator[Path]:
    """Yield a fresh temporary folder that replaces ``target`` when the block succeeds.

    ``target`` must pass :func:`~.safety.check_target` for a result folder whose
    ``marker`` file the block writes. On an exception (a signal included, once it is
    turned into one) the temporary folder is removed and ``target`` is left untouched.
    """
    raw = str(target)
    target = check_target(target, marker, reading=reading)
    pid = os.getpid()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(target.parent)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{pid}-", dir=target.parent))
        os.chmod(tmp, 0o755)   # mkdtemp makes it private; results are for everyone to read
    except OSError as exc:
        raise OutputError("--out", raw, f"cannot be written ({exc.strerror or exc})") from None
    old: Path | None = None
    try:
        yield tmp
        if not (tmp / marker).is_file():
            raise RuntimeError(f"a result folder must hold {marker}")
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-{pid}-", dir=target.parent))
            os.rename(target, old / "d")
        os.rename(tmp, target)
    except BaseException:
        if old is not None and (old / "d").exists() and not target.exists():
            os.rename(old / "d", target)          # interrupted between the two renames
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
