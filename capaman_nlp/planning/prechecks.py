"""Checks before a solve: the references that normalise f must exist, and a problem
whose rest poses leave the stroke range or cannot be held within the limits is proven
infeasible without one.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..exceptions import ProblemError
from ..model.actuators import motor_quantities
from ..model.dynamics import actuator_torques
from ..model.kinematics import platform_pose
from ..problem import Problem
from .verify import limit_excess

__all__ = ["SignedEnergyWarning", "check_reference", "ends_infeasible", "holding_violations"]


def ends_infeasible(problem: Problem) -> bool:
    """A proof of infeasibility: a pose every plan passes (the start, the end, each
    waypoint) leaves ``geometry.stroke`` on one of the problem's machines.
    """
    for _, machine in problem.machines:
        lo, hi = machine.geometry.stroke
        for pose in (pt.alpha for pt in problem.task_points):
            _, _, s = platform_pose(machine, pose)
            if np.any(s < lo) or np.any(s > hi):
                return True
    return False


def holding_violations(problem: Problem, model: str) -> list[str]:
    """A proof of infeasibility in words: every point where the task rests (the start, the
    end, each stop) must be held by a static torque tau = G(alpha) within the torque
    limits, and with motors within the current, voltage (R I) and motor-torque limits, on
    every machine of the problem (its scenarios); one sentence per leg, point and
    machine that cannot be (leg, pose, the torque, the limit, the scenario).
    """
    if problem.is_robust:
        return [
            f"{line} in scenario {name!r}"
            for name, m in problem.machines
            for line in _holding(m, model)
        ]
    return _holding(problem, model)


def _holding(problem: Problem, model: str) -> list[str]:
    out = []
    units = {"current": "A", "voltage": "V", "motor_torque": "N m"}
    for pt in (p for p in problem.task_points if p.rest):
        tau = np.asarray(
            actuator_torques(problem, pt.alpha[:, None], np.zeros((3, 1)), np.zeros((3, 1)), model)
        )
        pose = (
            f"{pt.key.removesuffix('_deg').removesuffix('.alpha_deg')} "
            f"{np.degrees(pt.alpha).round(3).tolist()} deg"
        )
        tl = problem.torque_limits
        quantities = [("torque", "limits.torque", tau, tl[:, 0], tl[:, 1], "N m")]
        if problem.actuators is not None:
            q = motor_quantities(
                problem.actuators.parameters, tau, np.zeros((3, 1)), np.zeros((3, 1)), exact=True
            )
            quantities += [
                (
                    k,
                    f"actuators.limits.{k}",
                    np.abs(q[k]),
                    np.full(3, -np.inf),
                    problem.motor_limits(k),
                    units[k],
                )
                for k in units
            ]
        for name, key, v, lo, hi, unit in quantities:
            _, ratio = limit_excess(v, lo, hi)
            for i in np.flatnonzero(ratio > 1.0):
                what = "a static torque" if name == "torque" else f"|{name}|"
                out.append(
                    f"leg {i + 1} needs {what} of {float(v[i, 0]):.4g} {unit} to hold {pose} "
                    f"({model} model), beyond {key}.{i} = {_bounds(lo[i], hi[i], name == 'torque')}"
                )
    return out


def _bounds(lo: float, hi: float, pair: bool) -> str:
    return f"[{lo:.4g}, {hi:.4g}]" if pair else f"{hi:.4g}"


def check_reference(problem: Problem, reference: tuple[float, float]) -> None:
    """E0 and J0 normalise f: they must not vanish. Warn about the signed energy, whose
    integral is the potential-energy change for every rest-to-rest motion.
    """
    E0, J0 = reference
    mode = problem.objective.energy
    if mode == "signed":
        warnings.warn(
            "objective.energy = 'signed' (the paper's eq. 17 as printed) does not depend on the "
            "trajectory for a rest-to-rest motion: it equals the potential-energy change",
            SignedEnergyWarning,
            stacklevel=4,
        )
    if not J0 > 1e-9:  # rad/s^3; round-off of D3 p on a still trajectory
        if problem.trajectory.start_deg == problem.trajectory.end_deg:
            raise ProblemError(
                "trajectory.end_deg",
                list(problem.trajectory.end_deg or ()),
                "equals start_deg: the initial trajectory does not move (J0 = 0)",
            )
        raise ProblemError(
            "trajectory.initial_control_points_deg",
            None,
            "the initial trajectory has no jerk (J0 = 0): J/J0 is undefined",
        )
    if problem.objective.weights[0] > 0 and not abs(E0) > 1e-12:
        raise ProblemError(
            "objective.energy",
            mode,
            f"E0 of the initial trajectory is {E0:.3g} J: "
            "E/E0 is undefined (start and end at one height with signed energy?)",
        )


class SignedEnergyWarning(UserWarning):
    """The signed actuator work is trajectory-independent for rest-to-rest motions."""
