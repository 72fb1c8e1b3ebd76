"""capaman_nlp: optimal rest-to-rest trajectories of the CaPaMan parallel manipulator.

What a user calls, imported here: read a problem (:func:`load_problem`), plan it
(:func:`solve`, or a :class:`Planner` to re-solve with new numbers), read and write
results (:func:`load_solution`, :func:`save_solution`, :meth:`Solution.sample`), run
studies (:func:`sweep`, :func:`sensitivity`), and the records they return. The physics
(:mod:`capaman_nlp.model`), the NLP (:mod:`capaman_nlp.transcription`) and the report
writers (:mod:`capaman_nlp.reports`) are reached through their subpackages.

Layers (each imports only from those before it; see docs/architecture.md):
``exceptions``/``units`` -> ``model`` -> ``problem`` -> ``records`` -> ``reports`` ->
``transcription`` -> ``planning`` -> ``studies`` -> ``apps``/``sim`` -> ``cli``.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .exceptions import CapamanError, OutputError, ProblemError, SolverError, UnreachablePoseError
from .planning import GASettings, Planner, SolveOptions, solve
from .problem import Problem, load_problem, problem_from_dict
from .records import Metrics, Sensitivity, Solution, Status, Verification
from .reports.loading import load_solution
from .reports.solution_files import save_solution
from .studies import sensitivity, sweep

__all__ = [
    "CapamanError",
    "OutputError",
    "ProblemError",
    "SolverError",
    "UnreachablePoseError",
    "Problem",
    "load_problem",
    "problem_from_dict",
    "solve",
    "Planner",
    "SolveOptions",
    "GASettings",
    "Solution",
    "Status",
    "Metrics",
    "Verification",
    "Sensitivity",
    "load_solution",
    "save_solution",
    "sweep",
    "sensitivity",
]
