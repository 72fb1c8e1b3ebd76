"""The ``replay`` command: read a solution folder, replay it, write the verdict.

Two replays: the plan's own torques on the mechanism of the plan's model (must track),
and, as a control, the torques of the other dynamic model on the same mechanism (a wrong
model: must visibly not track). Then the plan is executed as a robot would run it
(:mod:`.execution`: a controller, the whole task continuously, model error if asked).
Writes ``model.xml`` (the MJCF, for MuJoCo's viewer), ``replay.json``, ``replay.md``,
``replay_angles.png`` (planned vs simulated crank angles) and ``execution.png``
(tracking error and torques of the execution) into ``RESULT/replay/``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..reports.loading import load_solution
from ..reports.output import atomic_dir, dump_json
from ..reports.safety import MARKERS
from ..reports.style import DPI, use_style
from . import execution_report
from .execution import execute
from .replay import ReplayResult, mjcf, replay

#: Tracking tolerance [deg] of a correct replay (docs/replay.md). We measured 2e-4 deg over 0.3 s
#: with RK4 at dt = 1e-4 s and stiff constraints; the open-loop error grows with the
#: torque error (1e-4 N m bias -> 0.16 deg), so 0.01 deg leaves room for longer and
#: faster plans while staying 10x under the issue's 0.1 deg.
TOLERANCE_DEG = 0.01
#: Default RK4 step [s] per model: the simplified mechanism's 1 g legs are stiff, and its
#: error falls as dt^2 (1.3e-2 deg at 1e-4 s, 3.3e-3 deg at 5e-5 s on the default plan).
DEFAULT_DT = {"complete": 1e-4, "simplified": 5e-5}


def replay_solution_dir(
    result: Path,
    out: Path | None = None,
    dt: float | None = None,
    force: bool = False,
    execution: Mapping[str, Any] | None = None,
    scenario: str | None = None,
) -> tuple[str, bool]:
    """Replay ``result``'s plan (and the wrong model's torques); execute it; write the verdict.

    The solution is validated like a problem file; a plan whose status is not ok is
    refused unless ``force``; an edited ``solution.json`` fails its digest
    (:mod:`capaman_nlp.reports.digest`). ``execution``: keyword arguments of
    :func:`~.execution.execute` (default: computed torque on the nominal complete
    mechanism); ``dt`` applies to both. ``scenario``: a robust plan's scenario, whose
    machine both runs and (as the mechanism and the feedforward) stands for the nominal
    one, so the torques the plan bounded on it are the ones applied. Returns (text,
    tracks): the verdict is the open-loop replay's.
    """
    sol = load_solution(result)
    if not sol.ok and not force:
        raise ProblemError(
            "status",
            sol.status.value,
            "the plan is not a verified plan (replay it anyway with --force)",
        )
    where = []
    if scenario is not None:
        try:
            machine = sol.problem.scenario(scenario)
        except ProblemError as exc:
            raise ProblemError("--scenario", scenario, exc.reason) from None
        where = [
            f"On scenario {scenario!r} of the robust plan ({_changes(sol.problem, scenario)}): its "
            "machine is simulated and its inverse dynamics gives the torques.",
            "",
        ]
        sol = dataclasses.replace(sol, problem=machine)
    ex = execute(sol, **{"dt": dt, **(execution or {})})  # first: a bad option stops it at once
    problem, cp, Tt, model = sol.problem, sol.control_points, sol.travel_time, sol.model
    dt = DEFAULT_DT[model] if dt is None else dt
    other = "simplified" if model == "complete" else "complete"
    right = replay(problem, cp, Tt, model=model, dt=dt, path=sol.path)
    wrong = replay(problem, cp, Tt, model=model, torque_model=other, dt=dt, path=sol.path)
    ok = max(right.alpha_error_deg) <= TOLERANCE_DEG
    lines = [
        f"# MuJoCo replay of {problem.name}, {model} model",
        "",
        *where,
        f"Open loop, RK4, dt = {right.dt:.3g} s, {right.steps} steps over Tt = {Tt:.4f} s; torques "
        "evaluated from the solution's control points at the middle of each step.",
        "",
        "| torques applied | max abs alpha error, legs 1 / 2 / 3 [deg] | max P error [mm] | "
        "max closure residual [m] |",
        "| :-- | :-- | --: | --: |",
    ]
    for r in (right, wrong):
        lines.append(
            f"| {r.torques} model{' (the plan)' if r is right else ' (wrong model)'} | "
            f"{' / '.join(f'{e:.2e}' for e in r.alpha_error_deg)} | {r.platform_error_mm:.3g} | "
            f"{r.closure_residual_m:.2e} |"
        )
    lines += [
        "",
        f"Tolerance {TOLERANCE_DEG} deg: the plan {'tracks' if ok else 'does NOT track'}; "
        f"the wrong model is off by up to {max(wrong.alpha_error_deg):.3g} deg.",
    ]
    text = "\n".join(lines) + "\n\n" + execution_report.markdown(ex)
    target = out or result / "replay"
    with atomic_dir(target, MARKERS["replay"], reading=result) as tmp:
        (tmp / "model.xml").write_text(mjcf(problem, model, dt))  # opens in MuJoCo's viewer
        (tmp / "replay.json").write_text(
            dump_json(
                {
                    "tolerance_deg": TOLERANCE_DEG,
                    "tracks": ok,
                    "plan": right.summary(),
                    "wrong_model": wrong.summary(),
                    "execution": ex.summary(),
                }
            )
        )
        (tmp / "replay.md").write_text(text)
        _figure(right, wrong, tmp / "replay_angles.png", f"{problem.name}, {model} model")
        execution_report.figure(ex, tmp / "execution.png", f"{problem.name}, {model} plan")
    return text, ok


def _changes(problem: Any, name: str) -> str:
    """What scenario ``name`` changes from the nominal machine, in words."""
    entries = problem.scenarios.entries if problem.scenarios is not None else ()
    found = [", ".join(f"{k} = {v}" for k, v in e.changes) for e in entries if e.name == name]
    return (found[0] or "no change") if found else "the nominal machine"


def _figure(right: ReplayResult, wrong: ReplayResult, path: Path, title: str) -> None:
    use_style()
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 6.4))
    axes = fig.subplots(2, 1, sharex=True)
    colors = ("tab:blue", "tab:orange", "tab:green")
    for i in range(3):
        axes[0].plot(
            right.t,
            np.degrees(right.alpha_plan[i]),
            color=colors[i],
            lw=2.5,
            alpha=0.4,
            label=f"planned alpha_{i + 1}",
        )
        axes[0].plot(
            right.t,
            np.degrees(right.alpha_sim[i]),
            "--",
            color=colors[i],
            label=f"MuJoCo, {right.torques} torques",
        )
        axes[0].plot(
            wrong.t,
            np.degrees(wrong.alpha_sim[i]),
            ":",
            color=colors[i],
            label=f"MuJoCo, {wrong.torques} torques",
        )
        axes[1].semilogy(
            right.t[1:],
            np.abs(np.degrees(right.alpha_sim[i] - right.alpha_plan[i]))[1:] + 1e-12,
            "--",
            color=colors[i],
        )
        axes[1].semilogy(
            wrong.t[1:],
            np.abs(np.degrees(wrong.alpha_sim[i] - wrong.alpha_plan[i]))[1:] + 1e-12,
            ":",
            color=colors[i],
        )
    axes[0].set_ylabel("crank angle [deg]")
    axes[0].legend(fontsize=8, ncol=2)
    axes[0].set_title(f"Open-loop replay in MuJoCo, {title}", fontsize=9)
    axes[1].set_ylabel("abs tracking error [deg]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.subplots_adjust(left=0.12, right=0.97, top=0.94, bottom=0.08, hspace=0.1)
    fig.savefig(path, dpi=DPI)
