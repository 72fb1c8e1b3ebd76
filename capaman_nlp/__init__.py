"""capaman_nlp: optimal rest-to-rest trajectories of the CaPaMan parallel manipulator.

The public names are loaded on first use (PEP 562), so a command pays only for the
modules it runs.
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

from .exceptions import CapamanError, ProblemError, SolverError, UnreachablePoseError

_LAZY = {
    "Problem": "problem", "load_problem": "problem", "problem_from_dict": "problem",
    "ClampedBSpline": "bspline", "platform_pose": "kinematics", "platform_motion": "kinematics",
    "actuator_torques": "dynamics", "newton_euler_torques": "dynamics", "GASettings": "ga",
    "solve": "plan", "Planner": "solver", "Solution": "solver", "sensitivity": "sensitivities",
    "sweep": "studies", "build_nlp": "nlp",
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
