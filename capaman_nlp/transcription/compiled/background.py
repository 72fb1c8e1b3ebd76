"""The background build of a first run, and its marker.

A run that finds no usable library does not wait for one: it starts ``python -m
capaman_nlp compile --model MODEL`` detached, at the lowest CPU priority, and uses the
interpreted graph meanwhile, so a first run on an empty cache is no slower than an
interpreted one. The marker ``.capaman_node_MODEL.building`` in the cache says that a build
is under way; it is written when the build starts and removed when ``compile`` ends, and
a marker younger than a minute keeps other runs from starting another build.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from .cache import cache_dir

MARKER_FRESH_S = 60.0  # a marker this young means a build is under way [s]


def marker_path(model: str) -> Path:
    """Marker of a background build of ``model``'s libraries (both orders) under way."""
    return cache_dir() / f".capaman_node_{model}.building"


def _background_priority() -> None:
    """In the forked child before exec: lowest CPU priority, so that the build (and the C
    compilers it starts) yields the cores to the foreground solve of a first run.
    """
    os.nice(19)


def build_in_background(model: str, path: Path) -> bool:
    """Start ``python -m capaman_nlp compile --model MODEL`` detached (it builds both
    libraries), once per minute at most; whether it was started now.
    """
    marker = marker_path(model)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if marker.exists() and time.time() - marker.stat().st_mtime < MARKER_FRESH_S:
            return False  # another process is building it
        marker.write_text(str(os.getpid()))
        subprocess.Popen(
            [sys.executable, "-m", "capaman_nlp", "compile", "--model", model],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=_background_priority,
        )
    except OSError:
        return False
    return True
