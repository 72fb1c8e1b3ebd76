"""MuJoCo replay and execution of plans: an independent physics check and the plan run
as a robot would, closed loop and with model error (extra ``sim``; mujoco is imported
only when a simulation runs).

``execute(solution, control=..., perturb=..., ...)`` returns an :class:`Execution`
(docs/execution.md); ``replay`` (in :mod:`.replay`) is the open-loop check (docs/replay.md).
"""
from .control import CONTROLS, Controller, crank_inertia
from .execution import DwellError, Execution, PointError, execute
from .perturb import Change, perturbed

__all__ = ["CONTROLS", "Change", "Controller", "DwellError", "Execution", "PointError", "crank_inertia", "execute",
           "perturbed"]
