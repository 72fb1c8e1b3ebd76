"""MuJoCo replay and execution of plans: an independent physics check and the plan run
as a robot would, closed loop and with model error (extra ``sim``; mujoco is imported
only when a simulation runs).

``execute(solution, control=..., perturb=..., ...)`` returns an :class:`Execution`
(docs/execution.md); ``replay`` (in :mod:`.replay`) is the open-loop check (docs/replay.md);
``StudyExecutor()`` executes a study's plans: ``sweep(study, executor=StudyExecutor())``
(docs/studies.md#executing-the-plans). The modules, one concept each, in the order an execution
goes through them: docs/architecture.md#the-mujoco-layer-sim.
"""

from .control import CONTROLS, Controller, crank_inertia
from .execution import execute
from .execution_record import DwellError, Execution, PointError
from .perturb import Change, perturbed
from .study_execution import StudyExecutor

__all__ = [
    "CONTROLS",
    "Change",
    "Controller",
    "DwellError",
    "Execution",
    "PointError",
    "StudyExecutor",
    "crank_inertia",
    "execute",
    "perturbed",
]
