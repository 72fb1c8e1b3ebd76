"""What a study with ``compare: nominal`` adds (:mod:`capaman_nlp.studies.robustness`): the
nominal plan's columns in ``table.csv``, a section of ``summary.md`` and ``robustness.png``
(f* and Tt* of the robust and the nominal plan against the swept key, the nominal plan's
points that break a limit on some scenario marked).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .style import LEG_COLORS, legend_room


def nominal_row(r: dict[str, Any]) -> dict[str, Any]:
    """``table.csv``'s nominal columns of a row (none without a comparison)."""
    n = r.get("nominal")
    if not isinstance(n, dict):
        return {}
    price = 100.0 * (r["f"] - n["f"]) / n["f"] if r.get("ok") and n["f"] else float("nan")
    price = round(price, 6) + 0.0  # the same plan twice: 0, not -1e-13 printed as -0.00
    return {
        "nominal status": n["status"],
        "nominal f": n["f"],
        "nominal E [J]": n["E"],
        "nominal Tt [s]": n["Tt"],
        "nominal J [rad/s^3]": n["J"],
        "price of robustness f [%]": price,
        "nominal torque excess [N m]": n["torque_excess_Nm"],
        "nominal plan violates": "; ".join(n["violations"]) or "none",
    }


def robustness_lines(table: list[dict[str, Any]], keys: list[str]) -> list[str]:
    """summary.md's section: the robust plan against the nominal plan, point by point."""
    if not any("nominal f" in r for r in table):
        return []
    lines = [
        "",
        "## The price of robustness",
        "",
        "Each point's robust plan (it holds on every scenario of the point) beside the plan for "
        "the nominal machine alone, solved from the same start and checked on the same scenarios "
        "at 1 kHz. f* of both share the base problem's E0 and J0.",
        "",
        "| # | "
        + " | ".join(keys)
        + " | robust f* | nominal f* | price [%] | robust Tt* [s] | nominal Tt* [s] | "
        "nominal torque excess [N m] | the nominal plan violates |",
        "| "
        + " | ".join(["--:"] * (len(keys) + 1))
        + " | --: | --: | --: | --: | --: | --: | :-- |",
    ]
    for r in table:
        if "nominal f" not in r:
            continue
        vals = " | ".join(
            f"{r.get(k, ''):.4g}" if isinstance(r.get(k), float) else str(r.get(k, ""))
            for k in keys
        )
        lines.append(
            f"| {r['index']} | {vals} | {r['f']:.4f} | {r['nominal f']:.4f} | "
            f"{r['price of robustness f [%]']:.2f} | {r['Tt [s]']:.4f} | "
            f"{r['nominal Tt [s]']:.4f} | {r['nominal torque excess [N m]']:.4g} | "
            f"{r['nominal plan violates']} |"
        )
    return lines


def robustness_figure(data: dict[str, Any], key: str) -> Any:
    """f* and Tt* of the robust and the nominal plans against ``key``; crosses where the
    nominal plan breaks a limit on some scenario.
    """
    from ..units import key_label
    from .figures import new_figure

    rows = sorted(
        (r for r in data["rows"] if isinstance(r.get("nominal"), dict) and key in r["point"]),
        key=lambda r: float(r["point"][key]),
    )
    x = np.array([float(r["point"][key]) for r in rows])
    fig = new_figure(6.4, 5.6)
    axes = fig.subplots(2, 1, sharex=True)
    broken = np.array([bool(r["nominal"]["violations"]) for r in rows])
    for ax, m, unit in ((axes[0], "f", "-"), (axes[1], "Tt", "s")):
        robust = np.array([r[m] for r in rows], dtype=float)
        nominal = np.array([r["nominal"][m] for r in rows], dtype=float)
        ax.plot(
            x,
            robust,
            "o-",
            color=LEG_COLORS[0],
            ms=4,
            label="robust plan (holds on every scenario)",
        )
        ax.plot(x, nominal, "s--", color=LEG_COLORS[1], ms=4, label="nominal plan")
        if broken.any():
            ax.plot(
                x[broken],
                nominal[broken],
                "x",
                color="crimson",
                ms=9,
                mew=2,
                label="nominal plan breaks a limit on a scenario",
            )
        ax.set_ylabel(f"{m}* [{unit}]")
    axes[1].set_xlabel(key_label(key))
    axes[0].set_title(
        f"{data['study']['name']}: the price of robustness ({data['study']['model']} model)",
        fontsize=10,
    )
    return legend_room(fig, list(axes), 2, left=0.13, right=0.97, top=0.94, hspace=0.1)
