"""One matplotlib style for every figure of the project (Agg backend, fonts, grid, dpi),
and the line styles that mean the same thing in every figure.
"""

from __future__ import annotations

from typing import Any

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")
LEG_STYLES = ("-", "--", ":")  # solid: the plan, dashed: initial, dotted: limits
LEG_MARKERS = ("o", "s", "^")  # one per leg, so legs stay apart in greyscale too
DPI = 150

#: The initial trajectory: grey, dashed.
INITIAL: dict[str, Any] = {"color": "0.45", "ls": "--", "lw": 1.1}
#: A limit of the problem: red, dotted.
LIMIT: dict[str, Any] = {"color": "tab:red", "ls": ":", "lw": 1.2}
#: A bound the plan itself reached (+-J of the jerk term): black, dash-dotted.
BOUND: dict[str, Any] = {"color": "k", "ls": "-.", "lw": 0.8}
#: Waypoints and segment boundaries (vertical lines): thin, solid, purple; dwells: a band.
MARK: dict[str, Any] = {"color": "tab:purple", "ls": "-", "lw": 0.7, "alpha": 0.7}
DWELL: dict[str, Any] = {"color": "tab:purple", "alpha": 0.12, "lw": 0}


def use_style() -> None:
    """Select the non-interactive Agg backend and the project's rc settings (idempotent)."""
    import matplotlib

    matplotlib.use("Agg")
    matplotlib.rcParams.update(
        {
            "savefig.dpi": DPI,
            "font.size": 9,
            "axes.titlesize": 9,
            "legend.fontsize": 8,
            "xtick.labelsize": 8,
            "ytick.labelsize": 8,
            "axes.grid": True,
            "grid.alpha": 0.3,
            # titles at a fixed height: placing them by the tick labels
            # measured every panel, 0.04 s each
            "axes.titley": 1.0,
        }
    )


def legend_below(fig: Any, axes: Any, ncol: int = 4, y: float = 0.005) -> Any:
    """One legend for the whole figure, below the axes (never over data), of the distinct
    labels of ``axes``; the caller leaves room at the bottom (see :func:`bottom_for`).
    """
    seen: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab and not lab.startswith("_"):
                seen.setdefault(lab, h)
    if not seen:
        return None
    return fig.legend(
        list(seen.values()),
        list(seen.keys()),
        loc="lower center",
        bbox_to_anchor=(0.5, y),
        ncol=min(ncol, len(seen)),
        frameon=False,
    )


def bottom_for(fig: Any, n_labels: int, ncol: int = 4, xlabel: bool = True) -> float:
    """The bottom margin (figure fraction) that leaves room for a legend of ``n_labels`` in
    ``ncol`` columns below the x tick labels and x label.
    """
    rows = -(-max(n_labels, 0) // ncol)
    inches = 0.32 + (0.2 if xlabel else 0.0) + 0.2 * rows + 0.08
    return inches / fig.get_figheight()


def legend_room(fig: Any, axes: Any, ncol: int, xlabel: bool = True, **margins: float) -> Any:
    """``fig`` with its legend below the axes (:func:`legend_below`) and margins
    (``subplots_adjust`` keywords but ``bottom``) that leave room for it; returns ``fig``.
    """
    leg = legend_below(fig, axes, ncol=ncol)
    n = len(leg.get_texts()) if leg is not None else 0
    fig.subplots_adjust(bottom=bottom_for(fig, n, ncol=ncol, xlabel=xlabel), **margins)
    return fig
