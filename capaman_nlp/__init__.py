"""capaman_nlp: optimal rest-to-rest trajectories of the CaPaMan parallel manipulator.

Layers (each imports only from those before it; see docs/architecture.md):
``exceptions``/``units`` -> ``model`` -> ``problem`` -> ``records`` -> ``reports`` ->
``transcription`` -> ``planning`` -> ``studies`` -> ``apps``/``sim`` -> ``cli``.

The public names are loaded on first use (PEP 562), so a command pays only for the
modules it runs.
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

from .exceptions import CapamanError, ProblemError, SolverError, UnreachablePoseError

_LAZY = {
    "Problem": "problem", "load_problem": "problem", "problem_from_dict": "problem",
    "ClampedBSpline": "model.bspline", "platform_pose": "model.kinematics",
    "platform_motion": "model.kinematics", "actuator_torques": "model.dynamics",
    "newton_euler_torques": "model.dynamics", "GASettings": "planning.ga",
    "SolveOptions": "planning.options", "solve": "planning.solving", "Planner": "planning.planner",
    "Solution": "records", "Status": "records", "Metrics": "records", "Verification": "records",
    "Sensitivity": "records", "sensitivity": "studies.sensitivities", "sweep": "studies.runner",
    "build_nlp": "transcription.build", "save_solution": "reports.solution_files",
    "solution_dict": "reports.solution_files", "load_solution": "reports.loading",
}

__all__ = ["CapamanError", "ProblemError", "SolverError", "UnreachablePoseError", *_LAZY]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'capaman_nlp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
