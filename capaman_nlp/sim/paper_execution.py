"""``paper --execute``: the paper's plans run as a robot would
(docs/execution.md#the-papers-plans-executed).

Each machine's two plans (simplified and complete model) are executed on the complete
mechanism under the same computed-torque controller (default gains: 10 Hz, damping 1, from
the complete model at the start pose, which both plans share), nominal and with a payload
error of +-20 % and a link-mass error of +-10 %. The paper's machines carry no payload, so
the payload error is applied to what the platform carries, ``masses.platform`` (its default
plate inertia follows); the link masses are ``masses.crank``, ``masses.coupler`` and
``masses.bar`` together. Writes ``execution.md`` (the table and the conclusion),
``execution.json`` and ``execution.png`` into the paper's folder and returns the section
that ``report.md`` ends with.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..records import Solution
from ..reports.output import dump_json
from ..reports.style import DPI, use_style
from .execution import execute
from .execution_record import Execution

LINKS = ("masses.crank", "masses.coupler", "masses.bar")
CONDITIONS: tuple[tuple[str, dict[str, str]], ...] = (
    ("nominal", {}),
    ("payload +20 %", {"masses.platform": "+20%"}),
    ("payload -20 %", {"masses.platform": "-20%"}),
    ("link masses +10 %", {k: "+10%" for k in LINKS}),
    ("link masses -10 %", {k: "-10%" for k in LINKS}),
)
Runs = dict[tuple[str, str, str], Execution]


def _f(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def run_all(sols: Mapping[tuple[str, str], Solution]) -> Runs:
    """Every (machine, plan model, condition) execution,
    computed torque on the complete mechanism.
    """
    return {
        (name, model, label): execute(
            sol, "computed-torque", pert, mechanism="complete", keep_series=False
        )
        for (name, model), sol in sols.items()
        for label, pert in CONDITIONS
    }


def table(runs: Runs) -> list[str]:
    """One row per execution."""
    L = [
        "| machine | plan's model | mechanism error | crank error RMS / max [deg] | "
        "P error max [mm] | peak feedback [N m] | feedback share | "
        "within 0.1 mm of the end after [s] | P error at the end of the settle window [mm] | "
        "residual motion settles within 0.1 mm after [s] |",
        "| :-- | :-- | :-- | --: | --: | --: | --: | --: | --: | --: |",
    ]
    for (name, model, label), ex in runs.items():
        settle = "never" if ex.settle_s is None else f"{ex.settle_s:.3g}"
        L.append(
            f"| {name} | {model} | {label} | "
            f"{ex.alpha_rms_total_deg:.3g} / {ex.alpha_max_total_deg:.3g} | "
            f"{ex.platform_max_mm:.3g} | {max(ex.peak_feedback):.3g} | "
            f"{ex.feedback_share_total:.2g} | {settle} | {ex.settle_final_mm:.3g} | "
            f"{_f(ex.residual_s)} |"
        )
    return L


def conclusion(runs: Runs) -> list[str]:
    """What the numbers say, machine by machine (computed from them, not written by hand)."""
    out = []
    for name in dict.fromkeys(k[0] for k in runs):
        s0, c0 = runs[(name, "simplified", "nominal")], runs[(name, "complete", "nominal")]
        errs = {
            label: runs[(name, "complete", label)].alpha_max_total_deg
            for label, _ in CONDITIONS[1:]
        }
        worst = max(errs, key=lambda k: errs[k])
        simp = [runs[(name, "simplified", label)].alpha_max_total_deg for label, _ in CONDITIONS]
        a, c = s0.alpha_max_total_deg, errs[worst]
        out.append(
            f"- {name}: on the complete mechanism, under the same controller, the simplified "
            f"model's plan is off by up to {a:.3g} deg (feedback share "
            f"{s0.feedback_share_total:.2g}), the complete model's by {c0.alpha_max_total_deg:.2g} "
            f"deg (share {c0.feedback_share_total:.2g}). With the mass errors the complete plan "
            f"stays within {c:.3g} deg (worst: {worst}), the simplified plan within "
            f"{min(simp):.3g}-{max(simp):.3g} deg. Leaving the legs out of the model costs "
            f"{'more' if a > c else 'less'} tracking than any of these mass errors does ({a:.3g} "
            f"against {c:.3g} deg), and the feedback has to supply "
            f"{'more' if s0.feedback_share_total > c0.feedback_share_total else 'less'} of the "
            "torque."
        )
    return out


def figure(runs: Runs, path: Path) -> None:
    """Largest crank error and feedback share per condition, the two plans side by side."""
    use_style()
    from matplotlib.figure import Figure

    machines = list(dict.fromkeys(k[0] for k in runs))
    fig = Figure(figsize=(7.2, 2.9 * len(machines)))
    axes = np.atleast_2d(fig.subplots(len(machines), 2, sharex=True))
    x = np.arange(len(CONDITIONS))
    for r, name in enumerate(machines):
        for j, (model, color) in enumerate((("simplified", "tab:blue"), ("complete", "tab:red"))):
            exs = [runs[(name, model, label)] for label, _ in CONDITIONS]
            kw = {"width": 0.38, "color": color, "label": f"{model}-model plan"}
            axes[r, 0].bar(x + (j - 0.5) * 0.4, [e.alpha_max_total_deg for e in exs], **kw)
            axes[r, 1].bar(x + (j - 0.5) * 0.4, [100 * e.feedback_share_total for e in exs], **kw)
        axes[r, 0].set_yscale("log")
        axes[r, 1].set_yscale("log")
        axes[r, 0].set_ylabel("max crank error [deg]")
        axes[r, 1].set_ylabel("feedback share [%]")
        axes[r, 0].set_title(name, fontsize=9, loc="left")
        for ax in axes[r]:
            ax.grid(alpha=0.3, axis="y")
    for ax in axes[-1]:
        ax.set_xticks(x, [label for label, _ in CONDITIONS], rotation=30, ha="right", fontsize=7)
        ax.set_xlabel("mass error of the mechanism [%]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(
        "The paper's plans on the complete mechanism: computed torque, 10 Hz",
        fontsize=9,
        x=0.02,
        ha="left",
        y=0.99,
    )
    fig.legend(
        handles,
        labels,
        fontsize=7,
        ncol=2,
        loc="upper right",
        bbox_to_anchor=(0.99, 0.97),
        frameon=False,
    )
    fig.subplots_adjust(left=0.1, right=0.98, top=0.86, bottom=0.16, hspace=0.3, wspace=0.3)
    fig.savefig(path, dpi=DPI)


def execute_paper(sols: Mapping[tuple[str, str], Solution], folder: Path) -> str:
    """Run every execution and write ``execution.md``, ``execution.json``, ``execution.png``
    into ``folder``; returns the Markdown section for ``report.md``.
    """
    runs = run_all(sols)
    some = next(iter(runs.values()))
    body = [
        "Each plan is run on the complete mechanism (every body, as the robot is) by a "
        "computed-torque controller: its own torques as feedforward plus PD feedback on the "
        f"cranks, Kp = M_ii w^2, Kd = 2 zeta M_ii w for {some.bandwidth:g} Hz and zeta = "
        f"{some.damping:g}, M_ii of the complete model at the start pose, sampled at "
        f"{some.control_rate:.4g} Hz; then {some.settle_window:g} s holding the end pose. The "
        "mechanism is nominal, or its platform mass (what it carries: the paper's cases have no "
        "payload) is off by +-20 %, or its link masses (cranks, couplers, bars) by +-10 %; the "
        "plans and their feedforward stay nominal. Errors over the motion; the feedback share is "
        "the integral of the feedback torque squared over that of the applied torque "
        "(docs/execution.md).",
        "",
        *table(runs),
        "",
        *conclusion(runs),
    ]
    (folder / "execution.md").write_text(
        "\n".join(["# The paper's plans, executed", "", *body]) + "\n"
    )
    (folder / "execution.json").write_text(
        dump_json(
            [
                {"machine": k[0], "plan_model": k[1], "condition": k[2], **ex.summary()}
                for k, ex in runs.items()
            ]
        )
    )
    figure(runs, folder / "execution.png")
    return "\n".join(["", "## The plans executed closed loop (`--execute`)", "", *body]) + "\n"
