"""What the benchmark scripts share: the repository root on sys.path, the paper's four
cases, and timing a whole process.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from capaman_nlp.apps.paper import CASES  # noqa: E402,F401  (re-exported)


def timed_process(cmd: list[str], ok_codes: tuple[int, ...] = (0, 3)) -> tuple[float, str]:
    """(wall time [s], stdout) of a whole process run from the repository root."""
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t
    if r.returncode not in ok_codes:
        raise RuntimeError(f"{cmd} exited {r.returncode}: {r.stderr[-500:]}")
    return wall, r.stdout
