"""A study's executions: the executor a sweep with ``execution.*`` keys is given
(docs/studies.md#executing-the-plans).

The studies layer sits below this one and cannot import it; the command line (or a
script) passes ``StudyExecutor()`` to ``sweep(study, executor=...)``. Its settings are the
arguments of :func:`.execution.execute`, named as there (``control``, ``bandwidth``,
``kp``, ``perturb``, ...); its errors name the study's key (``execution.kp``,
``execution.perturb.masses.payload``). :func:`columns` is what a study's row gains.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ..exceptions import ProblemError
from ..problem import Problem
from ..records import Solution
from .control import Controller
from .execution import DEFAULT_SETTLE, check_run, execute
from .execution_record import Execution
from .perturb import perturbed
from .replay import _mujoco

#: The settings of an execution: the keyword arguments of execute() (keep_series aside).
CONTROLLER = ("control", "bandwidth", "damping", "kp", "kd", "control_rate", "noise_deg", "seed")
SETTINGS = (*CONTROLLER, "mechanism", "dt", "settle", "cycles", "perturb")


@contextmanager
def _named() -> Iterator[None]:
    """Name a setting's error by the study's key: ``kp`` -> ``execution.kp``, ``--perturb
    masses.payload`` -> ``execution.perturb.masses.payload``.
    """
    try:
        yield
    except ProblemError as exc:
        key = exc.key
        if key.startswith("--perturb"):
            key = "execution.perturb" + key[len("--perturb") :].replace(" ", ".", 1)
        elif key in SETTINGS:
            key = f"execution.{key}"
        raise ProblemError(key, exc.value, exc.reason) from None


def _need_mujoco() -> None:
    try:
        _mujoco()
    except ProblemError:
        raise ProblemError(
            "execution",
            "mujoco",
            "a study that executes its plans needs MuJoCo, the optional "
            "extra 'sim': pip install -e '.[sim]'",
        ) from None


@dataclass(frozen=True)
class StudyExecutor:
    """Executes a study's plans in MuJoCo (``capaman_nlp.studies.executing.Executor``).

    ``settings``: {name: value} for the arguments of :func:`.execution.execute` (defaults
    as there), ``perturb`` a mapping {machine key: value}.
    """

    def check(self, problem: Problem, settings: dict[str, Any]) -> None:
        """Refuse, without simulating, settings :meth:`run` would refuse on ``problem``'s plans.

        Raises:
            ProblemError: naming ``execution.<name>`` (or ``execution`` without MuJoCo).
        """
        _need_mujoco()
        for name, value in settings.items():
            if name not in SETTINGS:
                raise ProblemError(
                    f"execution.{name}",
                    value,
                    f"not an execution setting (allowed: {', '.join(SETTINGS)})",
                )
        with _named():
            Controller(**{k: settings[k] for k in CONTROLLER if k in settings})
            check_run(
                settings.get("settle", DEFAULT_SETTLE),
                settings.get("cycles", 1),
                settings.get("dt"),
                (problem.start_rad, problem.end_rad),
                settings.get("mechanism", "complete"),
            )
            perturbed(problem, settings.get("perturb"))

    def run(self, solution: Solution, settings: dict[str, Any]) -> dict[str, Any]:
        """Execute ``solution``'s plan with ``settings``; its :func:`columns`."""
        self.check(solution.problem, settings)
        with _named():
            return columns(execute(solution, **settings, keep_series=False))


def _legs(name: str, unit: str, values: tuple[float, ...]) -> dict[str, float]:
    return {f"{name}.{i} [{unit}]": float(v) for i, v in enumerate(values)}


def columns(ex: Execution) -> dict[str, Any]:
    """A study row's execution columns, units in the names, the most read first (the
    study's figures of an ``execution.*`` key draw the first four): over the motion the
    largest crank error over all legs, platform position error, the feedback's share of
    the torque effort and the mechanical energy spent; then the peak feedback torque, the
    longest saturation of a leg, the settling time, and the rest of docs/execution.md#metrics
    (largest over the legs where per leg), the gains applied; None for a time that never
    came (no settling within the window, no divergence).
    """
    out: dict[str, Any] = {
        "exec.alpha_max [deg]": ex.alpha_max_total_deg,
        "exec.platform_max [mm]": ex.platform_max_mm,
        "exec.feedback_share [-]": ex.feedback_share_total,
        "exec.E_mech [J]": sum(ex.mechanical_energy),
        "exec.peak_feedback [N m]": max(ex.peak_feedback),
        "exec.saturated [s]": max(ex.saturated_s),
        "exec.settle [s]": ex.settle_s,
        "exec.alpha_rms [deg]": ex.alpha_rms_total_deg,
        "exec.platform_rms [mm]": ex.platform_rms_mm,
        "exec.tilt_max [deg]": ex.tilt_max_deg,
        "exec.peak_torque [N m]": max(ex.peak_torque),
        "exec.feedback_effort [N^2 m^2 s]": ex.feedback_effort_total,
        "exec.E_mech_plan [J]": sum(ex.mechanical_energy_plan),
    }
    if ex.electrical_energy is not None and ex.electrical_energy_plan is not None:
        out.update(
            {
                "exec.E_elec [J]": sum(ex.electrical_energy),
                "exec.E_elec_plan [J]": sum(ex.electrical_energy_plan),
            }
        )
    out.update(
        {
            "exec.saturation_max [N m]": max(ex.saturation_max),
            "exec.settle_final [mm]": ex.settle_final_mm,
            "exec.residual [s]": ex.residual_s,
            "exec.closure [m]": ex.closure_residual_m,
            "exec.diverged [s]": ex.diverged_s,
            **_legs("exec.kp", "N m/rad", ex.kp),
            **_legs("exec.kd", "N m s/rad", ex.kd),
        }
    )
    return {k: (None if v is None else float(v)) for k, v in out.items()}
