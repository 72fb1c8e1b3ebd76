"""The planning layer: IPOPT on a built NLP, fine-grid verification, the GA seed and the
strategies behind ``solve``.
"""

from .ga import GASettings, GeneticAlgorithm
from .options import SolveOptions
from .planner import Planner
from .solving import solve, solve_with_planner
from .verify import verify

__all__ = [
    "GASettings",
    "GeneticAlgorithm",
    "Planner",
    "SolveOptions",
    "solve",
    "solve_with_planner",
    "verify",
]
