"""Files of a sensitivity study: the binding limits in words, df*/dtheta, a bar chart.

``sensitivity.json`` (``parameters: {"<dotted.key>": {"value", "df_dp", "unit"}}``),
``sensitivity.md``, ``sensitivity.png`` (elasticities) and the solution's own
``solution.json``, written atomically into one folder.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..records import Sensitivity, Solution
from .output import atomic_dir, dump_json
from .safety import MARKERS
from .solution_files import solution_dict, time_reference_words
from .style import DPI, use_style


def binding_limits(sens: list[Sensitivity]) -> list[dict[str, Any]]:
    """The limits whose multipliers are not zero, said as a researcher reads them."""
    out = []
    for s in sens:
        if not s.key.startswith(("limits.", "geometry.stroke")) or abs(s.df_dp) < 1e-9:
            continue
        lower = s.key.endswith(".0")
        direction = "lowering" if lower else "raising"
        out.append(
            {
                "key": s.key,
                "value": s.value,
                "unit": s.unit,
                "df_dp": s.df_dp,
                "reading": f"{s.key} = {s.value:g} {s.unit} binds: {direction} it by 1 {s.unit} "
                f"changes f* by {(-1 if lower else 1) * s.df_dp:+.4g}",
            }
        )
    return out


def sensitivity_markdown(sol: Solution, sens: list[Sensitivity]) -> str:
    """The binding limits in words, then every df*/dtheta with its elasticity."""
    lines = [
        f"# Sensitivity of the optimum: {sol.problem.name}, {sol.model} model",
        "",
        f"f* = {sol.optimal.f:.6f} ({sol.status}); first-order, valid while the active set "
        "does not change.",
        "",
        "## Binding limits",
        "",
    ]
    bind = binding_limits(sens)
    lines += [f"- {b['reading']}" for b in bind] or ["- none: no limit binds at this optimum"]
    ref = sol.problem.objective.reference or {}
    lines += [
        "",
        "References held fixed for every perturbation: "
        f"E0 = {ref.get('energy', float('nan')):.6g} J, "
        f"J0 = {ref.get('jerk', float('nan')):.6g} rad/s^3, {time_reference_words(sol.problem)} "
        "(objective.reference).",
        "",
        "## Sensitivities",
        "",
        "| parameter | value | unit | df*/dtheta [1/unit] | elasticity [-] | dE*/dtheta [J/unit] "
        "| dTt*/dtheta [s/unit] | dJ*/dtheta [rad/s^3/unit] |",
        "| :-- | --: | :-- | --: | --: | --: | --: | --: |",
    ]
    for s in sens:
        el = s.elasticity / sol.optimal.f if sol.optimal.f else float("nan")
        lines.append(
            f"| {s.key} | {s.value:.6g} | {s.unit} | {s.df_dp:.6g} | {el:.4g} | {s.dE_dp:.4g} | "
            f"{s.dTt_dp:.4g} | {s.dJ_dp:.4g} |"
        )
    lines += [
        "",
        "Elasticity: (theta / f*) df*/dtheta, the % change of f* per % change of theta.",
        "df*/dtheta by the envelope theorem at the IPOPT solution; dE*, dTt*, dJ* by central "
        "differences of warm-started re-solves (step 1e-4 of the value).",
        "Torque and stroke limits are imposed at the quadrature nodes and knots; their "
        "multipliers are those of the node constraints.",
    ]
    return "\n".join(lines) + "\n"


def write_sensitivity(sol: Solution, sens: list[Sensitivity], directory: str | Path) -> str:
    """Write sensitivity.json, sensitivity.md, sensitivity.png and the solution files."""
    text = sensitivity_markdown(sol, sens)
    with atomic_dir(Path(directory), MARKERS["sensitivity"]) as tmp:
        data = {
            "problem": sol.problem.to_dict(),
            "model": sol.model,
            "status": sol.status,
            "f": sol.optimal.f,
            "parameters": {s.key: s.to_dict() for s in sens},
            "binding": binding_limits(sens),
            "active_constraints": [asdict(c) for c in sol.active_constraints],
            "reference": sol.problem.objective.reference,
            "units": {
                "df_dp": "1/unit",
                "dE_dp": "J/unit",
                "dTt_dp": "s/unit",
                "dJ_dp": "rad/s^3/unit",
            },
            "method": "df_dp: envelope theorem at the IPOPT solution, "
            "dL/dp . dp/dtheta - lambda . dbound/dtheta; "
            "dE_dp, dTt_dp, dJ_dp: central differences of warm-started re-solves",
        }
        (tmp / "sensitivity.json").write_text(dump_json(data))
        (tmp / "solution.json").write_text(dump_json(solution_dict(sol)))
        (tmp / "sensitivity.md").write_text(text)
        _bar_chart(sol, sens, tmp / "sensitivity.png")
    return text


PHYSICAL = ("masses.", "geometry.", "platform_inertia", "gravity")


def _bar_chart(sol: Solution, sens: list[Sensitivity], path: Path) -> None:
    use_style()
    sensitivity_figure(sol, sens).savefig(path, dpi=DPI)


def sensitivity_figure(sol: Solution, sens: list[Sensitivity]) -> Any:
    """Elasticities of f* as bars (red: raising the parameter raises f*, blue: lowers it;
    zero ones dropped), the machine's physical parameters in a panel of their own (the
    weights and limits, often ten times larger, would dwarf them); a matplotlib Figure.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    items = [
        (s.key, s.elasticity / sol.optimal.f) for s in sens if s.value != 0 and abs(s.df_dp) > 1e-12
    ]
    peak = max((abs(v) for _, v in items), default=0.0)
    dropped = [k for k, v in items if abs(v) <= 1e-9 * peak]  # zero: dropped
    items = [(k, v) for k, v in items if abs(v) > 1e-9 * peak]
    panels = [
        ("machine (physical parameters)", [kv for kv in items if kv[0].startswith(PHYSICAL)]),
        ("task (weights, limits, T0)", [kv for kv in items if not kv[0].startswith(PHYSICAL)]),
    ]
    panels = [(t, sorted(p, key=lambda kv: abs(kv[1]))) for t, p in panels if p] or [
        ("no parameter moves f*", [])
    ]
    heights = [max(len(p), 2) for _, p in panels]
    fig = Figure(figsize=(7.0, 0.3 * sum(heights) + 1.6 + 0.9 * len(heights)))
    axes = fig.subplots(len(heights), 1, gridspec_kw={"height_ratios": heights}, squeeze=False)[
        :, 0
    ]
    for ax, (title, p) in zip(axes, panels):
        ax.barh([k for k, _ in p], [v for _, v in p], color=[_colour(v, peak) for _, v in p])
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(title, fontsize=9)
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(False, axis="y")
        ax.set_ylabel("parameter theta [its unit]")
        ax.set_xlabel("elasticity of f*: (theta / f*) df*/dtheta [-]")
    fig.suptitle(
        f"Sensitivity of f* = {sol.optimal.f:.4f}, {sol.problem.name}, {sol.model} model",
        fontsize=10,
    )
    handles = [
        Patch(color="tab:red", label="raising theta raises f*"),
        Patch(color="tab:blue", label="raising theta lowers f*"),
        Patch(color="0.7", label="negligible (< 0.1 % of the largest)"),
    ]
    note = f"; {len(dropped)} parameters with zero elasticity not shown" if dropped else ""
    fig.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.005),
        ncol=3,
        frameon=False,
        title=f"bar colour{note}",
        title_fontsize=8,
    )
    h = fig.get_figheight()
    fig.subplots_adjust(
        left=0.36,
        right=0.97,
        top=1 - 0.6 / h,
        bottom=1.0 / h,
        hspace=0.9 * len(heights) / max(h - 1.6, 1.0),
    )
    return fig


def _colour(v: float, peak: float) -> str:
    """Red: raising theta raises f*; blue: lowers it; grey: under 0.1 % of the largest bar."""
    if abs(v) < 1e-3 * peak:
        return "0.7"
    return "tab:red" if v > 0 else "tab:blue"
