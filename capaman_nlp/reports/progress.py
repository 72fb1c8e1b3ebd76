"""Progress you can see: tqdm bars on stderr, per GA generation, sweep point or paper case.

A bar shows elapsed time and an estimate of the rest. Bars are off with ``--quiet`` and
when stderr is not a terminal, unless ``--progress`` asks for them (then they print as
plain lines, one update per step, which a log or a test can read). tqdm is imported only
by a bar that shows.
"""

from __future__ import annotations

import sys
import time
from typing import Any


def wanted(quiet: bool, forced: bool) -> bool:
    """Whether to show progress: ``--progress`` forces it;
    ``--quiet`` or a non-terminal stderr hides it.
    """
    return forced or (not quiet and sys.stderr.isatty())


class Bar:
    """A progress bar of ``total`` steps of ``unit`` (nothing when disabled): tqdm's live bar
    on a terminal, else one line per step in tqdm's format (readable in a log).
    """

    def __init__(self, total: int, desc: str, unit: str, enabled: bool) -> None:
        self._bar: Any = None
        self._lines: dict[str, Any] | None = None
        if not enabled:
            return
        from tqdm import tqdm  # only when a bar shows: 80 ms of import otherwise

        self._meter = tqdm.format_meter
        if sys.stderr.isatty():
            self._bar = tqdm(
                total=total, desc=desc, unit=unit, file=sys.stderr, leave=True, dynamic_ncols=True
            )
        else:
            self._lines = {
                "total": total,
                "desc": desc,
                "unit": unit,
                "t0": time.monotonic(),
                "n": 0,
            }

    @property
    def enabled(self) -> bool:
        """Whether the bar shows anything."""
        return self._bar is not None or self._lines is not None

    def update_to(self, done: int, **postfix: Any) -> None:
        """Move the bar to ``done`` steps (and show ``postfix`` values, e.g. best f)."""
        if self._bar is not None:
            if postfix:
                self._bar.set_postfix(postfix, refresh=False)
            self._bar.update(done - self._bar.n)
        elif self._lines is not None and done != self._lines["n"]:
            ln = self._lines
            ln["n"] = done
            extra = ", ".join(f"{k}={v}" for k, v in postfix.items()) or None
            sys.stderr.write(
                self._meter(
                    done,
                    ln["total"],
                    time.monotonic() - ln["t0"],
                    prefix=ln["desc"],
                    unit=ln["unit"],
                    postfix=extra,
                    ncols=100,
                )
                + "\n"
            )
            sys.stderr.flush()

    def close(self) -> None:
        """Finish the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self._lines = None


def ga_callback(bar: Bar) -> Any:
    """A GA ``progress(generation, best f, feasible share, elapsed)`` that moves ``bar``."""

    def report(gen: int, best: float, feasible: float, elapsed: float) -> None:
        bar.update_to(gen, best_f=f"{best:.4g}", feasible=f"{100 * feasible:.0f}%")

    return report
