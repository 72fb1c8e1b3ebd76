"""The studies layer: parameter sweeps, epsilon-constraint fronts and sensitivities."""

from .executing import Executor, executes
from .runner import mark_pareto, run_block, sweep
from .sensitivities import SensitivityModel, default_keys, sensitivity, value_of
from .study import load_study, point_problem, resolve_study

__all__ = [
    "Executor",
    "executes",
    "SensitivityModel",
    "default_keys",
    "sensitivity",
    "value_of",
    "load_study",
    "point_problem",
    "resolve_study",
    "mark_pareto",
    "run_block",
    "sweep",
]
