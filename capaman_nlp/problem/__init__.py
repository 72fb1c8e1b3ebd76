"""The problem layer: validated problem data, YAML reading and the pose checks."""

from .actuators import Actuators
from .poses import pose_check
from .problem import (
    Geometry,
    Limits,
    Masses,
    Objective,
    Problem,
    TrajectorySpec,
    Transcription,
    plate_inertia,
    problem_from_dict,
)
from .reader import find_problem, installed_problems, load_problem

__all__ = [
    "Actuators",
    "Geometry",
    "Limits",
    "Masses",
    "Objective",
    "Problem",
    "TrajectorySpec",
    "Transcription",
    "find_problem",
    "installed_problems",
    "load_problem",
    "pose_check",
    "plate_inertia",
    "problem_from_dict",
]
