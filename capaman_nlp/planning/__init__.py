"""The planning layer: IPOPT on a built NLP, fine-grid verification, the GA seed and the
strategies behind ``solve``.
"""
from .ga import GASettings, GeneticAlgorithm
from .ipopt import Planner
from .options import SolveOptions
from .strategies import solve, solve_with_planner
from .verify import verify

__all__ = ["GASettings", "GeneticAlgorithm", "Planner", "SolveOptions", "solve", "solve_with_planner",
           "verify"]
