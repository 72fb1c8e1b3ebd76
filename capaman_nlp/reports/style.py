"""One matplotlib style for every figure of the project (Agg backend, fonts, grid, dpi)."""
from __future__ import annotations

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")
DPI = 100

#: rc settings on top of matplotlib's defaults (the figures set sizes explicitly today).
_RC: dict[str, object] = {"savefig.dpi": DPI}


def use_style() -> None:
    """Select the non-interactive Agg backend and the project's rc settings (idempotent)."""
    import matplotlib
    matplotlib.use("Agg")
    matplotlib.rcParams.update(_RC)
