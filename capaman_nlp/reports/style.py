"""One matplotlib style for every figure of the project (Agg backend, fonts, grid, dpi)."""
from __future__ import annotations

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")
LEG_STYLES = ("-", "--", ":")          # solid: the plan, dashed: initial, dotted: limits
LEG_MARKERS = ("o", "s", "^")          # one per leg, so legs stay apart in greyscale too
DPI = 150



def use_style() -> None:
    """Select the non-interactive Agg backend and the project's rc settings (idempotent)."""
    import matplotlib
    matplotlib.use("Agg")
    matplotlib.rcParams.update({"savefig.dpi": DPI, "font.size": 9, "axes.titlesize": 9,
                                "legend.fontsize": 8, "xtick.labelsize": 8, "ytick.labelsize": 8})
