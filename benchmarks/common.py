"""What the benchmark scripts share: the repository root on sys.path, the paper's four
cases, and timing a whole process.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from capaman_nlp.apps.paper import CASES  # noqa: E402,F401  (re-exported)

T = TypeVar("T")


def timed_process(
    cmd: list[str], ok_codes: tuple[int, ...] = (0, 3), env: dict[str, str] | None = None
) -> tuple[float, str]:
    """(wall time [s], stdout) of a whole process run from the repository root (``env``:
    its environment, default this one's).
    """
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    wall = time.perf_counter() - t
    if r.returncode not in ok_codes:
        raise RuntimeError(f"{cmd} exited {r.returncode}: {r.stderr[-500:]}")
    return wall, r.stdout


def median_time(fn: Callable[[], T], runs: int) -> tuple[float, T]:
    """(median wall time [s] of ``runs`` calls of ``fn``, the last call's result)."""
    times, out = [], None
    for _ in range(max(runs, 1)):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out  # type: ignore[return-value]


def write_section(path: Path, name: str, text: str) -> None:
    """Replace (or append) the section between ``<!-- name -->`` markers of a Markdown file,
    so that each benchmark script owns its part of results/benchmarks.md.
    """
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    block = f"{start}\n{text.rstrip()}\n{end}\n"
    old = path.read_text() if path.exists() else ""
    if start in old and end in old:
        head, rest = old.split(start, 1)
        new = head + block + rest.split(end, 1)[1].lstrip("\n")
    else:
        new = old.rstrip() + "\n\n" + block if old else block
    path.write_text(new)


def runs_argument(doc: str | None, default: int = 3) -> int:
    """The ``--runs`` of a benchmark script's command line (runs per measurement; medians)."""
    ap = argparse.ArgumentParser(description=(doc or "").splitlines()[0] if doc else None)
    ap.add_argument(
        "--runs",
        type=int,
        default=default,
        help="runs per measurement, median reported (default: %(default)s)",
    )
    return int(ap.parse_args().runs)


def publish(name: str, text: str) -> None:
    """Write ``text`` as the section ``name`` of results/benchmarks.md and print it."""
    write_section(ROOT / "results" / "benchmarks.md", name, text)
    print(text)


def kept_sections(path: Path, owner: str) -> str:
    """The marked sections of ``path`` that another script wrote (to keep on rewriting)."""
    import re

    old = path.read_text() if path.exists() else ""
    return "".join(
        m.group(0) + "\n"
        for m in re.finditer(r"<!-- ([\w-]+) -->.*?<!-- /\1 -->", old, re.S)
        if m.group(1) != owner
    )
