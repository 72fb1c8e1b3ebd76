"""One matplotlib style for every figure of the project (Agg backend, fonts, grid, dpi)."""
from __future__ import annotations

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")
DPI = 100



def use_style() -> None:
    """Select the non-interactive Agg backend and the project's rc settings (idempotent)."""
    import matplotlib
    matplotlib.use("Agg")
    # on top of matplotlib's defaults (the figures set their sizes explicitly)
    matplotlib.rcParams.update({"savefig.dpi": DPI})
