"""The model layer: B-splines, closed-form kinematics, inverse dynamics, sampling.

Pure functions of crank angles and a machine's parameter vector; nothing here knows
what a problem file is. Every formula is written once, on CasADi symbols.
"""

from .bspline import ClampedBSpline, evaluate
from .dynamics import MODELS, actuator_torques, newton_euler_torques, potential_energy
from .inverse import inverse_kinematics
from .kinematics import platform_motion, platform_pose, pose_function
from .machine import N_PARAM, PARAM_NAMES, parameters_of
from .sampling import Samples, energy, fine_grid, max_jerk, sample

__all__ = [
    "ClampedBSpline",
    "evaluate",
    "MODELS",
    "actuator_torques",
    "newton_euler_torques",
    "potential_energy",
    "inverse_kinematics",
    "platform_motion",
    "platform_pose",
    "pose_function",
    "N_PARAM",
    "PARAM_NAMES",
    "parameters_of",
    "Samples",
    "energy",
    "fine_grid",
    "max_jerk",
    "sample",
]
