"""Redo the paper's study (``python -m capaman_nlp paper``): four cases, report, figures.

Cases: the prototype and the robust machine, each with the simplified and the complete
model, the paper's weights K = 0.3/0.3/0.4, T0 = 0.3 s and limits, the paper's ends (v = 0
only, 8 control points), planned by GA + IPOPT
(the GA alone is the first stage of the same run, so both are reported). ``report.md``
sets our numbers beside the paper's Tables 2, 3, 5, 6 and 7 and says what agrees and what
cannot; ``fig3``..``fig6`` match the paper's Figs 3-6 (initial vs optimal, both models
overlaid). ``report.md`` holds no wall times (those go to ``timings.json``), so a rerun on
the same machine reproduces it byte for byte.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..model.dynamics import potential_energy
from ..model.sampling import fine_grid, sample
from ..planning.solving import solve
from ..problem import load_problem
from ..records import Solution
from ..reports.output import atomic_dir, dump_json
from ..reports.safety import MARKERS
from ..reports.solution_files import performance_index, solution_dict, summary_markdown
from ..reports.style import DPI, use_style
from ..studies.study import with_reference
from .inspect import average_abs_torque

CASES = (
    ("capaman_prototype", "simplified"),
    ("capaman_prototype", "complete"),
    ("robust_hypothetical", "simplified"),
    ("robust_hypothetical", "complete"),
)
#: The paper's Tables 2, 3, 5, 6 (E in the paper's "N m/s^2") and Table 7 (N m).
PAPER: dict[tuple[str, str], dict[str, Any]] = {
    ("capaman_prototype", "simplified"): {
        "table": "Table 2",
        "initial": (1.00, 210.99, 0.30, 826.0),
        "optimal": (0.70, 87.66, 0.48, 202.0),
        "avg_tau": (0.1939, 0.3953, 0.1085),
    },
    ("capaman_prototype", "complete"): {
        "table": "Table 3",
        "initial": (1.00, 316.99, 0.30, 827.0),
        "optimal": (0.71, 144.69, 0.48, 199.0),
        "avg_tau": (0.3548, 0.6524, 0.1806),
    },
    ("robust_hypothetical", "simplified"): {
        "table": "Table 5",
        "initial": (1.00, 9212.7, 0.30, 1059.0),
        "optimal": (0.60, 1934.7, 0.44, 252.4),
        "avg_tau": (4.7567, 6.7544, 1.6853),
    },
    ("robust_hypothetical", "complete"): {
        "table": "Table 6",
        "initial": (1.00, 13386.0, 0.30, 910.5),
        "optimal": (0.64, 3833.5, 0.47, 218.1),
        "avg_tau": (7.9213, 14.7554, 3.2302),
    },
}
KEYS = ("f", "E", "Tt", "J")
#: The paper's formulation: v = 0 only at the ends, 8 control points (4 free) per angle.
PAPER_ENDS = {"trajectory.boundary": "velocity", "trajectory.control_points": 8}
#: The same freedom with smooth ends (v = a = 0): 10 control points, 4 free.
SMOOTH_ENDS = {"trajectory.boundary": "acceleration", "trajectory.control_points": 10}


#: ``--execute``: runs the solved cases (each plan) and writes into the output folder;
#: returns the section ``report.md`` ends with (the CLI passes sim.paper_execution.execute_paper:
#: apps and sim are one layer and stay apart).
Executor = Callable[[dict[tuple[str, str], Solution], Path], str]


def run_paper(
    problems: Path,
    out: Path,
    rng_seed: int = 0,
    progress: Callable[[int], None] | None = None,
    execute: Executor | None = None,
) -> Path:
    """Solve the four cases (the paper's ends) and, beside each, the same case with smooth
    ends normalised by the same E0, J0; write the report, figures and per-case solutions;
    with ``execute``, also the plans executed closed loop (``paper --execute``).
    """
    sols, smooth, timings = {}, {}, {}
    for name, model in CASES:
        t = time.perf_counter()
        base = load_problem(problems / f"{name}.yaml")
        paper = with_reference(base.replace(PAPER_ENDS), model)
        sols[(name, model)] = solve(paper, model, start="ga", rng_seed=rng_seed)
        timings[f"{name}-{model}"] = {
            "wall_s": time.perf_counter() - t,
            "stages": {s.stage: s.time_s for s in sols[(name, model)].stages},
        }
        ref = paper.objective.reference
        smooth[(name, model)] = solve(
            base.replace({**SMOOTH_ENDS, "objective.reference": ref}),
            model,
            start="ga",
            rng_seed=rng_seed,
        )
        if progress is not None:
            progress(len(sols))
    with atomic_dir(out, MARKERS["paper"]) as tmp:
        executed = "" if execute is None else execute(sols, tmp)
        (tmp / "report.md").write_text(report(sols) + smooth_section(sols, smooth) + executed)
        (tmp / "timings.json").write_text(dump_json(timings))
        for (name, model), sol in sols.items():
            case = tmp / f"{name}-{model}"
            case.mkdir()
            (case / "solution.json").write_text(dump_json(solution_dict(sol)))
            (case / "summary.md").write_text(summary_markdown(sol))
        figures(sols, tmp)
    return out


def smooth_section(
    sols: dict[tuple[str, str], Solution], smooth: dict[tuple[str, str], Solution]
) -> str:
    """What smooth ends cost: each case with the paper's ends (v = 0) beside smooth ends
    (v = a = 0), both with 4 free control points per angle and the same E0, J0, T0.
    """
    L = [
        "",
        "## Smooth ends: what honesty costs",
        "",
        "The paper's ends hold only v = 0, so every plan above starts and stops with a step in "
        "acceleration, hence in torque, that J never counts. Beside each, the same case with "
        "v = a = 0 at both ends (`trajectory.boundary: acceleration`, 10 control points: the same "
        "4 free per angle), f normalised by the same E0, J0 and T0.",
        "",
        "| case | f, paper's ends | f, smooth | Tt [s], paper's / smooth | "
        "J [rad/s^3], paper's / smooth | "
        "end steps of the paper's plan: acceleration [rad/s^2], torque [N m] |",
        "| :-- | --: | --: | --: | --: | :-- |",
    ]
    for key, sol in sols.items():
        sm, st = smooth[key], sol.verification.end_steps
        L.append(
            f"| {key[0]}, {key[1]} | {sol.optimal.f:.3f} | {sm.optimal.f:.3f} ({sm.status}) | "
            f"{sol.optimal.Tt:.3f} / {sm.optimal.Tt:.3f} | "
            f"{sol.optimal.J:.1f} / {sm.optimal.J:.1f} | "
            f"{max(st['acceleration']):.3g}, {max(st['torque']):.3g} |"
        )
    return "\n".join(L) + "\n"


def _avg(sol: Solution, initial: bool) -> np.ndarray:
    pr = sol.problem
    if initial:
        return average_abs_torque(
            pr, sol.model, pr.initial_control_points_rad, pr.trajectory.initial_time
        )
    return average_abs_torque(pr, sol.model, sol.control_points, sol.travel_time)


def report(sols: dict[tuple[str, str], Solution]) -> str:
    """``report.md``: our numbers beside the paper's Tables 2, 3, 5, 6 and 7."""
    L = [
        "# The paper's study, redone",
        "",
        "Produced by `python -m capaman_nlp paper`. Four cases: the CaPaMan prototype and the "
        "robust hypothetical machine, each with the simplified (platform only) and the complete "
        "(every body) dynamic model; the paper's weights K = (0.3, 0.3, 0.4), T0 = 0.3 s, "
        "crank-angle and time limits. Start and end poses, torque limits, platform inertia and "
        "control-point count are this project's assumptions (the paper gives none of them; see "
        "`problems/*.yaml`). Energy E is the actuators' absolute mechanical work in joules "
        '(docs/model.md), the paper\'s is in "N m/s^2"; only ratios compare.',
        "",
    ]
    for (name, model), sol in sols.items():
        pap = PAPER[(name, model)]
        pi = performance_index(sol)
        pp = [100 * (a - b) / a for a, b in zip(pap["initial"], pap["optimal"])]
        ga = next(s for s in sol.stages if s.stage == "ga")
        verified = (
            "all limits and end conditions hold"
            if sol.verification.ok
            else "violated " + ", ".join(sol.verification.violated)
        )
        L += [
            f"## {name}, {model} model (paper's {pap['table']})",
            "",
            "| | f | E | Tt [s] | J [rad/s^3] |",
            "| :-- | --: | --: | --: | --: |",
            f"| ours, initial | {sol.initial.f:.3f} | {sol.initial.E:.4g} J | "
            f"{sol.initial.Tt:.3f} | {sol.initial.J:.1f} |",
            f"| ours, GA alone | {ga.f:.3f} | {ga.E:.4g} J | {ga.Tt:.3f} | {ga.J:.1f} |",
            f"| ours, GA + IPOPT | {sol.optimal.f:.3f} | {sol.optimal.E:.4g} J | "
            f"{sol.optimal.Tt:.3f} | {sol.optimal.J:.1f} |",
            f"| ours, performance index | {pi['f']:.1f} % | {pi['E']:.1f} % | - | "
            f"{pi['J']:.1f} % |",
            f"| paper, initial | {pap['initial'][0]:.2f} | {pap['initial'][1]:g} | "
            f"{pap['initial'][2]:.2f} | {pap['initial'][3]:g} |",
            f"| paper, optimal (GA) | {pap['optimal'][0]:.2f} | {pap['optimal'][1]:g} | "
            f"{pap['optimal'][2]:.2f} | {pap['optimal'][3]:g} |",
            f"| paper, performance index | {pp[0]:.1f} % | {pp[1]:.1f} % | - | {pp[3]:.1f} % |",
            "",
            f"Status {sol.status}; verification on the 1 kHz grid: {verified}.",
            "",
        ]
    L += [
        "## Average |tau| per leg (the paper's Table 7), N m",
        "",
        "Time average of |tau_i| over the motion. The paper does not say whether its Table 7 is of "
        "the initial or the optimal trajectory; both of ours are given.",
        "",
        "| machine, model | ours initial (legs 1 / 2 / 3) | ours optimal (legs 1 / 2 / 3) | "
        "paper (legs 1 / 2 / 3) |",
        "| :-- | :-- | :-- | :-- |",
    ]
    for (name, model), sol in sols.items():
        a0, a1, pap = _avg(sol, True), _avg(sol, False), PAPER[(name, model)]["avg_tau"]
        L.append(
            f"| {name}, {model} | {' / '.join(f'{v:.4f}' for v in a0)} | "
            f"{' / '.join(f'{v:.4f}' for v in a1)} | {' / '.join(f'{v:.4f}' for v in pap)} |"
        )
    L += ["", "## What agrees, what differs, and why", ""] + discussion(sols)
    return "\n".join(L) + "\n"


def discussion(sols: dict[tuple[str, str], Solution]) -> list[str]:
    """The report's last section: what agrees with the paper, what differs, and why."""
    out = []
    for name in ("capaman_prototype", "robust_hypothetical"):
        s, c = sols[(name, "simplified")], sols[(name, "complete")]
        ratio = c.initial.E / s.initial.E
        pap = PAPER[(name, "complete")]["initial"][1] / PAPER[(name, "simplified")]["initial"][1]
        taus, tauc = _avg(s, True), _avg(c, True)
        more = [str(i + 1) for i in range(3) if tauc[i] > taus[i]]
        out.append(
            f"- {name}: the complete model needs more energy than the simplified one for the same "
            f"initial trajectory, {ratio:.2f}x (paper {pap:.2f}x): "
            f"{'agrees' if ratio > 1 else 'differs'} with the paper's conclusion. Average |tau|, "
            f"complete / simplified, legs 1 / 2 / 3: {' / '.join(f'{v:.2f}' for v in tauc / taus)} "
            f"(higher on leg{'s' if len(more) > 1 else ''} {', '.join(more) or 'none'}; the paper "
            "has the complete model higher on all three)."
        )
    gap_p = (
        _avg(sols[("capaman_prototype", "complete")], True).sum()
        - _avg(sols[("capaman_prototype", "simplified")], True).sum()
    )
    gap_r = (
        _avg(sols[("robust_hypothetical", "complete")], True).sum()
        - _avg(sols[("robust_hypothetical", "simplified")], True).sum()
    )
    out.append(
        f"- The torque gap between the models is larger on the robust machine ({gap_r:.2f} N m "
        f"summed over the legs against {gap_p:.3f} N m for the prototype), as the paper reports: "
        "heavy legs matter."
    )
    better = all(
        sol.optimal.f < next(st for st in sol.stages if st.stage == "ga").f for sol in sols.values()
    )
    out.append(
        f"- GA + IPOPT reaches a lower f than the GA alone (the paper's method) in "
        f"{'all four cases' if better else 'not every case'}; see `results/benchmarks.md` for the "
        "times, and for how far a 20x longer GA run gets."
    )
    for (name, model), sol in sols.items():
        pr = sol.problem
        dV = potential_energy(pr, pr.end_rad, model) - potential_energy(pr, pr.start_rad, model)
        ga = next(st for st in sol.stages if st.stage == "ga")
        paper = PAPER[(name, model)]
        out.append(
            f"- {name}, {model}: f {sol.optimal.f:.3f} (paper {paper['optimal'][0]:.2f}); the GA "
            f"alone reaches {ga.f:.3f}. J falls by {performance_index(sol)['J']:.0f} % (paper "
            f"{100 - 100 * paper['optimal'][3] / paper['initial'][3]:.0f} %). E falls by "
            f"{performance_index(sol)['E']:.1f} % (paper "
            f"{100 - 100 * paper['optimal'][1] / paper['initial'][1]:.0f} %): the absolute work of "
            "a rest-to-rest motion cannot go below the potential-energy change, here dV = "
            f"{dV:.4g} J = {100 * dV / sol.initial.E:.0f} % of E0."
        )
    out += [
        "- Why the energy reductions cannot match: the paper's printed energy (eq. 17, signed "
        "work) equals the potential-energy change for every rest-to-rest motion of a frictionless "
        "mechanism, so it cannot be what was minimised; its unit (N m/s^2) and magnitudes (211 for "
        "a 3 kg platform moved a few mm in 0.3 s) are not joules of actuator work either. We "
        "minimise the absolute work, whose floor is dV.",
        "- Why the travel times differ (paper 0.44-0.48 s, ours shorter): with K2 = 0.3 on Tt/T0 "
        "and an energy term that barely depends on Tt, stretching the motion buys jerk (J ~ Tt^-3) "
        "at a linear cost in time; the balance of our f lies where the marginal gains meet. The "
        "paper's J/J0 = 0.245 ~ (0.30/0.48)^3 says its GA optimum was close to a pure time stretch "
        "of the initial trajectory (docs/model.md); the gradient method also reshapes the "
        "trajectory and reaches a lower f.",
        "- Unknowns: the paper's initial trajectory, start and end points, platform inertia, "
        "torque limits and number of control points; its eqs. (6) and (8)-(9) are replaced by "
        "exact virtual-power dynamics (docs/model.md lists the differences). Absolute E, and hence "
        "the paper's E columns, are not comparable; ratios, the model ordering and the jerk and "
        "time trends are.",
    ]
    return out


def figures(sols: dict[tuple[str, str], Solution], directory: Path) -> None:
    """fig3/fig5: torques per leg, fig4/fig6: 3-D path of P; initial and optimal, both models."""
    use_style()
    from matplotlib.figure import Figure

    for name, fig_t, fig_p in (
        ("capaman_prototype", "fig3", "fig4"),
        ("robust_hypothetical", "fig5", "fig6"),
    ):
        data = {}
        for model in ("simplified", "complete"):
            sol = sols[(name, model)]
            pr = sol.problem
            T0 = pr.trajectory.initial_time
            data[model] = (
                sample(
                    pr,
                    model,
                    pr.initial_control_points_rad,
                    T0,
                    fine_grid(T0),
                    pr.trajectory.degree,
                ),
                sol.sample(),
            )
        fig = Figure(figsize=(6.4, 7.4))
        axes = fig.subplots(3, 1, sharex=True)
        styles = {"simplified": ("tab:blue", "-"), "complete": ("tab:red", "-")}
        for i, ax in enumerate(axes):
            for model, (ini, opt) in data.items():
                color, _ = styles[model]
                ax.plot(ini.t, ini.tau[i], ":", color=color, label=f"initial, {model}")
                ax.plot(opt.t, opt.tau[i], "-", color=color, label=f"optimal, {model}")
            ax.set_ylabel(f"tau_{i + 1} [N m]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, ncol=2)
        axes[0].set_title(f"Actuator torques, {name} (paper's Fig. {fig_t[-1]})", fontsize=10)
        axes[-1].set_xlabel("t [s]")
        fig.subplots_adjust(left=0.13, right=0.97, top=0.95, bottom=0.07, hspace=0.12)
        fig.savefig(directory / f"{fig_t}_{name}_torques.png", dpi=DPI)

        fig = Figure(figsize=(6.4, 5.2))
        ax = fig.add_subplot(projection="3d")
        for model, (ini, opt) in data.items():
            color, _ = styles[model]
            ax.plot(*(1e3 * ini.P), ":", color=color, label=f"initial, {model}")
            ax.plot(*(1e3 * opt.P), "-", color=color, label=f"optimal, {model}")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        ax.set_title(
            f"Path of the platform centre P, {name} (paper's Fig. {fig_p[-1]})", fontsize=9
        )
        ax.legend(fontsize=7)
        fig.savefig(directory / f"{fig_p}_{name}_path.png", dpi=DPI)
