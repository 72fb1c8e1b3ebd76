"""The per-machine graph of a plan (:class:`MachineGraph`): one machine's per-node physics
chained to a plan's control points and segment times.

:func:`machine_graph` builds the nominal machine's graph from the discretisation and the
parameter symbols; :func:`machines` adds each scenario's, the same graph with that
scenario's model and motor parameters. A plan's outputs on each machine give the path
constraint groups (:data:`PATH`, :func:`path_rows`, :func:`path_shapes`) and each machine's
energy of holding a task's stops (:func:`hold_energies`). The full NLP (:mod:`.build`) and
the kinematic one (:mod:`.kinematic`) both use them; this module imports neither.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..model.bspline import ClampedBSpline
from ..model.dynamics import torque_function
from ..problem import Problem
from .compiled import compiled_map, compiled_node_function
from .layout import Layout
from .motors import leg_weighted, motor_terms
from .nodes import node_map
from .parameters import MOTOR_GROUPS
from .scaling import per_leg, scales


def rowmajor(m: Any) -> Any:
    """A matrix as one column, row after row (leg after leg)."""
    return ca.vec(m.T)


@dataclass
class MachineGraph:
    """One machine's per-node physics, chained to a plan's control points.

    A segment's control points ``cp`` (3, n) and time ``T`` give its rates and
    accelerations at the Nc constraint points (the basis ``A``: value, first and second
    derivative, each (n, Nc) sparse) and its jerk per knot span (``D3``); the per-node map
    ``node`` gives the power, torques, strokes and reach of this machine at the same
    points, the first ``N`` of them the Gauss nodes, from its model parameters ``pm``
    (symbols of p, as are the energy coefficients ``ce`` and the motors' ``act`` and
    ``electric``). :meth:`segment` returns one segment's outputs, :meth:`plan` every
    segment's, concatenated, with the plan's energy E [J] (:meth:`work`: the node
    quadrature, weights ``wdm``); :meth:`path` scales a plan's outputs into the
    path-constraint groups (``scales``, order of :data:`PATH`); :meth:`hold` is the energy
    of resting at a task's stops. The scenarios' graphs differ from the nominal one only in
    ``pm`` and ``act`` (:func:`machines`).
    """

    problem: Problem
    model: str
    node: Any
    A: list[Any]
    D3: Any
    wdm: Any
    N: int
    pm: Any
    ce: Any
    act: Any
    electric: Any
    scales: dict[str, np.ndarray]

    def work(self, pw: Any) -> Any:
        """Sum over legs and nodes of w_k (c+ max(p, 0) + c- max(-p, 0)): E_k / T_k [W]."""
        return ca.sum2(self.wdm * ca.sum1(leg_weighted(self.ce, ca.fmax(pw, 0), ca.fmax(-pw, 0))))

    def segment(self, cp: Any, T: Any) -> dict[str, Any]:
        """Outputs of one segment: energy power at the N nodes, torques, strokes, reach and
        the scaled motor and kinematic groups at the constraint points, jerks per span.
        """
        pw, tau, s, reach = self.node(cp, T, self.pm)
        out = {
            "pw": pw[:, : self.N],
            "tau": tau,
            "s": s,
            "reach": reach,
            "jerk": ca.mtimes(cp, self.D3.T) / T**3,
        }
        dal, ddal = (
            ca.mtimes(cp, self.A[1]) / T,
            ca.mtimes(cp, self.A[2]) / T**2,
        )  # at the constraint points
        if self.problem.actuators is not None:
            pe, motor = motor_terms(self.act, self.electric, dal, ddal, tau, pw, self.scales)
            out["pw"] = pe[:, : self.N]
            out.update(motor)
        sc = self.scales
        out["velocity"] = per_leg(dal, sc["velocity"])
        out["acceleration"] = per_leg(ddal, sc["acceleration"])
        out["jerk_limit"] = per_leg(out["jerk"], sc["jerk_limit"])
        out["work"] = T * self.work(out["pw"])
        return out

    def hold(self, poses: list[Any], dwell: Any) -> Any:
        """Energy [J] of resting at the task's points for their dwell times: the supply
        power of holding each pose (the motors' copper loss; 0 for a mechanical energy),
        from the static torque at that one pose.
        """
        rest = ca.DM.zeros(3, 1)
        total = 0.0
        for j, P in enumerate(poses):
            tau = torque_function(self.model)(P, rest, rest, self.pm)
            pe, _ = motor_terms(self.act, self.electric, rest, rest, tau, rest, self.scales)
            total = total + dwell[j] * ca.sum1(pe)
        return total

    def plan(self, full: list[Any], times: list[Any]) -> dict[str, Any]:
        """Every segment's outputs, concatenated along columns; ``E`` the summed work [J]."""
        parts = [self.segment(cp, T) for cp, T in zip(full, times)]
        out = {k: ca.horzcat(*[q[k] for q in parts]) for k in parts[0] if k != "work"}
        out["E"] = sum(q["work"] for q in parts[1:]) + parts[0]["work"]
        return out

    def path(self, o: dict[str, Any]) -> list[Any]:
        """The path-constraint groups of a plan's outputs, scaled, each (rows, columns)
        (order of :data:`PATH`).
        """
        sc = self.scales
        rows = [
            per_leg(o["tau"], sc["torque"]),
            per_leg(o["s"], sc["stroke"]),
            o["reach"],
            o["velocity"],
            o["acceleration"],
            o["jerk_limit"],
        ]
        return rows + [o[k] for k in MOTOR_GROUPS if k in o]


#: The path-constraint groups, in the order of :meth:`MachineGraph.path`.
PATH = ("torque", "stroke", "reach", "velocity", "acceleration", "jerk_limit", *MOTOR_GROUPS)


def machine_graph(
    problem: Problem,
    model: str,
    spline: ClampedBSpline,
    uc: np.ndarray,
    w: np.ndarray,
    params: Layout,
    p: Any,
    hessian: str,
    compiled: bool,
) -> tuple[MachineGraph, bool]:
    """The nominal machine's graph (and whether its node map runs as compiled C): the basis
    at the constraint points uc, (n, Nc) sparse (the support), the node map, the
    parameters of the machine, the energy and the motors, the row scales.
    """
    A = [ca.sparsify(ca.DM(spline.basis_matrix(uc, k).T)) for k in range(3)]
    node, is_compiled = _node(model, spline.n, A, hessian, compiled)
    return MachineGraph(
        problem=problem,
        model=model,
        node=node,
        A=A,
        D3=ca.sparsify(ca.DM(spline.span_jerk_matrix())),
        wdm=ca.DM(w).T,
        N=len(w),
        pm=params.get(p, "model").T,
        ce=params.get(p, "energy"),
        act=params.get(p, "act"),
        electric=params.get(p, "electric"),
        scales=scales(problem),
    ), is_compiled


def _node(model: str, n: int, A: list[Any], hessian: str, compiled: bool) -> tuple[Any, bool]:
    """The per-node map: compiled (with second derivatives for the exact Hessian) unless
    compiling is off or unavailable.
    """
    fun = compiled_node_function(model, second_order=hessian == "exact") if compiled else None
    if fun is not None:
        return compiled_map(fun, n, A), True
    return node_map(
        model, n, [np.array(a) for a in A], custom_jacobian=hessian == "limited-memory"
    ), False


def machines(G: MachineGraph, params: Layout, p: Any, K: int) -> list[MachineGraph]:
    """The graph of each machine: the nominal ``G``, then each scenario's, which differ only
    in their model and motor parameters (rows of ``scen_model`` and ``scen_act``).
    """
    out = [G]
    for k in range(1, K):
        act = (
            params.get(p, "scen_act")[3 * (k - 1) : 3 * k, :]
            if G.problem.actuators is not None
            else G.act
        )
        out.append(dataclasses.replace(G, pm=params.get(p, "scen_model")[k - 1, :].T, act=act))
    return out


def hold_energies(
    graphs: list[MachineGraph], poses: list[Any], dwell: Any, task: bool
) -> list[Any]:
    """Each machine's energy of holding a task's stops [J] (0 without motors or a task)."""
    motors = graphs[0].problem.actuators is not None
    return [Gk.hold(poses, dwell) if task and motors else 0.0 for Gk in graphs]


def path_rows(
    graphs: list[MachineGraph], outs: list[dict[str, Any]], sets: dict[str, tuple[int, ...]]
) -> list[Any]:
    """Every path group over its machines (``sets``, :func:`.parameters.machine_sets`),
    row-major: a group's columns hold the nominal machine's points, then the next
    machine's, so each group keeps one row per leg.
    """
    per_machine = [Gk.path(o) for Gk, o in zip(graphs, outs)]
    groups = [g for g in PATH if g not in MOTOR_GROUPS or graphs[0].problem.actuators is not None]
    return [
        rowmajor(ca.horzcat(*[per_machine[k][j] for k in sets[g]])) for j, g in enumerate(groups)
    ]


def path_shapes(problem: Problem, Nc: int, n: int) -> list[tuple[int, int]]:
    """(rows, columns per segment) of each path group that exists, in the order of
    :data:`PATH`: ``Nc`` constraint points, or the ``n - 3`` knot spans for the jerk.
    """
    shapes = [(3, Nc), (3, Nc), (2, Nc), (3, Nc), (3, Nc), (3, n - 3)]
    return shapes + ([(3, Nc)] * 3 if problem.actuators is not None else [])
