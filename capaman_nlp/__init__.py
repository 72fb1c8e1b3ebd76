"""capaman_nlp: optimal rest-to-rest trajectories of the CaPaMan parallel manipulator."""
from .exceptions import CapamanError, ProblemError, SolverError, UnreachablePoseError
from .problem import Problem, load_problem, problem_from_dict
from .bspline import ClampedBSpline
from .kinematics import platform_pose, platform_motion
from .dynamics import actuator_torques, newton_euler_torques
from .ga import GASettings
from .plan import solve
from .solve import Planner, Solution
from .sensitivity import sensitivity
from .studies import sweep

__all__ = ["CapamanError", "ProblemError", "SolverError", "UnreachablePoseError", "Problem",
           "load_problem", "problem_from_dict", "ClampedBSpline", "platform_pose",
           "platform_motion", "actuator_torques", "newton_euler_torques", "GASettings", "solve",
           "Planner", "Solution", "sensitivity", "sweep"]
__version__ = "0.1.0"
