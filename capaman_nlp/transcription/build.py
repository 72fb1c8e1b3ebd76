"""Building the NLP's graph (:func:`build_nlp`); the NLP itself and the maths are in :mod:`.nlp`.

A single move is one segment; a task has S segments (:mod:`.segments`), each with its
own time T_k, evaluated by the same per-node map. Every per-segment quantity is
concatenated along columns, segment after segment, so each constraint group keeps one
row per leg.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ProblemError
from ..model.bspline import ClampedBSpline
from ..model.dynamics import check_model, torque_function
from ..problem import Problem
from .compiled import compiled_map, compiled_node_function
from .layout import Layout
from .motors import leg_weighted, motor_terms
from .nlp import NLP
from .nodes import node_map
from .parameters import MOTOR_GROUPS, bounds, parameter_layout, parameter_values
from .scaling import per_leg, scales
from .segments import SegmentLayout, assemble, derived_points


def rowmajor(m: Any) -> Any:
    """A matrix as one column, row after row (leg after leg)."""
    return ca.vec(m.T)


@dataclass
class _Graph:
    """The pieces every evaluation of a plan shares (symbols, basis data, node map)."""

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
        out = {"pw": pw[:, :self.N], "tau": tau, "s": s, "reach": reach,
               "jerk": ca.mtimes(cp, self.D3.T) / T ** 3}
        dal, ddal = ca.mtimes(cp, self.A[1]) / T, ca.mtimes(cp, self.A[2]) / T ** 2   # at the constraint points
        if self.problem.actuators is not None:
            pe, motor = motor_terms(self.act, self.electric, dal, ddal, tau, pw, self.scales)
            out["pw"] = pe[:, :self.N]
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
        """The path-constraint groups of a plan's outputs, scaled (order of :data:`PATH`)."""
        sc = self.scales
        rows = [rowmajor(per_leg(o["tau"], sc["torque"])), rowmajor(per_leg(o["s"], sc["stroke"])), rowmajor(o["reach"]),
                rowmajor(o["velocity"]), rowmajor(o["acceleration"]), rowmajor(o["jerk_limit"])]
        return rows + [rowmajor(o[k]) for k in MOTOR_GROUPS if k in o]


def _node(model: str, n: int, A: list[Any], hessian: str, compiled: bool) -> tuple[Any, bool]:
    """The per-node map: compiled (with second derivatives for the exact Hessian) unless
    compiling is off or unavailable.
    """
    fun = compiled_node_function(model, second_order=hessian == "exact") if compiled else None
    if fun is not None:
        return compiled_map(fun, n, A), True
    return node_map(model, n, [np.array(a) for a in A], custom_jacobian=hessian == "limited-memory"), False


def _task_rows(seg: SegmentLayout, full: list[Any], times: list[Any], dwell: Any) -> dict[str, Any]:
    """Task-only groups: derived control points in the crank box [rad], the passage time of
    every inner point [s] (segment times and earlier dwells), the task's total time [s].
    """
    S = seg.segments
    hull = derived_points(seg, full)
    passage = [sum(times[:j]) + ca.sum2(dwell[:, :j]) for j in range(1, S)]
    return {"hull": (3, hull.shape[1], rowmajor(hull)),
            "window": (1, S - 1, ca.vertcat(*passage)),        # a task has S >= 2
            "task_time": (1, 1, _total(times, dwell))}


def _total(times: list[Any], dwell: Any) -> Any:
    """The whole time [s]: the segment times and every dwell (none for a single move)."""
    return sum(times[1:], times[0]) + ca.sum2(dwell)


def build_nlp(problem: Problem, model: str = "complete", *, nodes_per_span: int | None = None,
              hessian: str = "exact", compiled: bool = True) -> NLP:
    """Build the NLP of ``problem`` (see :mod:`.nlp`).

    Args:
        problem: validated problem; model: ``"simplified"`` or ``"complete"``;
        nodes_per_span: Gauss-Legendre nodes per knot span (default from the problem);
        hessian: ``"exact"`` or ``"limited-memory"`` (stored for the solver).

    Returns:
        :class:`NLP` with symbols, bounds, parameters and the initial guess.

    The steps, in the order of the module doc of :mod:`.nlp`: the discretisation
    (:func:`_discretisation`), the variables and parameters, the per-node graph, E0 and J0
    of the initial plan (:func:`_references`), the objective (:func:`_objective`), the
    scaled constraint groups and their bounds, the GA's reduced problem
    (:func:`_reduced_terms`).
    """
    check_model(model)
    if hessian not in ("exact", "limited-memory"):
        raise ProblemError("hessian", hessian, "must be 'exact' or 'limited-memory'")
    problem, spline, u, w, uc = _discretisation(problem, nodes_per_span)
    n, N = spline.n, len(u)
    seg = SegmentLayout.of(n, [pt.rest for pt in problem.task_points], problem.trajectory.fixed_ends,
                           problem.trajectory.cycle)
    S, F, task = seg.segments, seg.junctions, problem.is_task
    shapes = {"cp": (3, sum(seg.free)), "Tt": (1, S), "J": (1, 1), "pp": (3, S * N), "pm": (3, S * N)}
    blocks = Layout.of({**shapes, **({"va": (3, 2 * F)} if F else {})})
    params = parameter_layout(n, S if task else 1)
    x, p = ca.MX.sym("x", blocks.size), ca.MX.sym("p", params.size)
    start, end = params.get(p, "start").T, params.get(p, "end").T
    poses = [start] + ([params.get(p, "via")[k, :].T for k in range(S - 1)] if task else []) + [end]
    dwell = params.get(p, "dwell") if task else ca.MX(1, 1)      # a single move: no dwell (0)
    G, is_compiled = _graph(problem, model, spline, uc, w, params, p, hessian, compiled)
    va = blocks.get(x, "va") if F else None
    Tv = blocks.get(x, "Tt")
    times = [Tv[k] for k in range(S)]
    full = assemble(seg, spline, blocks.get(x, "cp"), va, poses, times)
    E0, J0, hold = _references(G, params, p, n, S, poses, dwell)
    o = G.plan(full, times)
    f, t_all = _objective(G, blocks, x, params.get(p, "K"), params.get(p, "T0"), times, dwell, hold, E0)
    T0, jerk = params.get(p, "T0"), o["jerk"] / J0
    groups, g = _constraints(G, o, blocks.get(x, "pp") - blocks.get(x, "pm") - o["pw"] * T0 / E0, jerk,
                             blocks.get(x, "J"), _task_rows(seg, full, times, dwell) if task else {}, len(uc), n)
    lbx, ubx, lbg, ubg = bounds(problem, blocks, groups, G.scales)
    funcs = {
        "terms": _reduced_terms(seg, spline, G, poses, dwell, hold, p),
        "control_points": ca.Function("control_points", [x, p], [ca.horzcat(*full)]),
        "lifted": ca.Function("lifted", [x, p], [ca.mmax(ca.fabs(jerk)), rowmajor(o["pw"] * T0 / E0)]),
        "metrics": ca.Function("metrics", [x, p], [f, o["E"] + hold, t_all, ca.mmax(ca.fabs(jerk)) * J0, E0, J0],
                               ["x", "p"], ["f", "E", "Tt", "J", "E0", "J0"]),
        "z_of_x": ca.Function("z_of_x", [x], [ca.vertcat(rowmajor(blocks.get(x, "cp")),
                                                          rowmajor(va) if F else ca.MX(0, 1), Tv.T)]),
    }
    nlp = NLP(problem=problem, model=model, spline=spline, nodes=u, weights=w, points=uc, x=x, p=p, f=f,
              g=g, blocks=blocks, params=params, groups=groups, lbx=lbx, ubx=ubx, lbg=lbg,
              ubg=ubg, x0=np.zeros(blocks.size), p0=parameter_values(problem, params),
              scales=G.scales, hessian=hessian, funcs=funcs, compiled=is_compiled, segments=seg)
    nlp.x0 = nlp.pack(*nlp.initial_plan(problem))
    return nlp


def _graph(problem: Problem, model: str, spline: ClampedBSpline, uc: np.ndarray, w: np.ndarray, params: Layout,
           p: Any, hessian: str, compiled: bool) -> tuple[_Graph, bool]:
    """The per-node graph of every segment (and whether it runs as compiled C): the basis
    at the constraint points uc, (n, Nc) sparse (the support), the node map, the
    parameters of the machine, the energy and the motors, the row scales.
    """
    A = [ca.sparsify(ca.DM(spline.basis_matrix(uc, k).T)) for k in range(3)]
    node, is_compiled = _node(model, spline.n, A, hessian, compiled)
    return _Graph(problem=problem, model=model, node=node, A=A, D3=ca.sparsify(ca.DM(spline.span_jerk_matrix())),
                  wdm=ca.DM(w).T, N=len(w), pm=params.get(p, "model").T, ce=params.get(p, "energy"),
                  act=params.get(p, "act"), electric=params.get(p, "electric"), scales=scales(problem)), is_compiled


def _constraints(G: _Graph, o: dict[str, Any], split: Any, jerk: Any, Jv: Any, task_rows: dict[str, Any],
                 Nc: int, n: int) -> tuple[Layout, Any]:
    """(layout, g) of the constraint groups, in order: the power split (``split`` = pp - pm -
    p T0/E0 = 0 at the nodes), the jerk epigraph (+-jerk/J0 - J <= 0 per span), the scaled
    path groups at the ``Nc`` constraint points of each segment, a task's rows.
    """
    S = o["jerk"].shape[1] // (n - 3)                # segments of n - 3 spans each
    parts = {
        "power": (3, split.shape[1], rowmajor(split)),
        "jerk": (2 * 3, S * (n - 3), ca.vertcat(rowmajor(jerk - Jv), rowmajor(-jerk - Jv))),
        **dict(zip(PATH, [(r, S * c, e) for (r, c), e in zip(_path_shapes(G.problem, Nc, n), G.path(o))])),
        **task_rows,
    }
    return Layout.of({k: (r, c) for k, (r, c, _) in parts.items()}), ca.vertcat(*[e for _, _, e in parts.values()])


def _discretisation(problem: Problem, nodes_per_span: int | None) -> tuple[Problem, ClampedBSpline, Any, Any, Any]:
    """(problem with its nodes per span, spline, Gauss nodes u and weights w on [0, 1], the
    constraint points uc): path constraints hold at the nodes and at the knots, t = 0 and
    t = T_k included, since the accelerations, hence the torques, peak at the ends.
    """
    nps = problem.transcription.nodes_per_span if nodes_per_span is None else nodes_per_span
    if nodes_per_span is not None:
        problem = problem.replace({"transcription.nodes_per_span": nps})
    spline = ClampedBSpline(problem.trajectory.control_points, problem.trajectory.degree)
    u, w = spline.gauss_nodes(nps)
    return problem, spline, u, w, np.concatenate([u, spline.breakpoints])


def _references(G: _Graph, params: Layout, p: Any, n: int, S: int, poses: list[Any],
                dwell: Any) -> tuple[Any, Any, Any]:
    """(E0 [J], J0 [rad/s^3], hold [J]): the energy and peak jerk of the initial plan, whose
    control points and segment times are parameters (objective.reference where given), and
    a task's energy of holding its stops.
    """
    task = "T0s" in params.entries                  # a task: its initial segment times are parameters
    cp0 = params.get(p, "cp0")
    T0s = params.get(p, "T0s") if task else params.get(p, "T0")
    o0 = G.plan([cp0[:, k * n:(k + 1) * n] for k in range(S)], [T0s[k] for k in range(S)])
    hold = G.hold(poses, dwell) if task and G.problem.actuators is not None else 0.0
    ref = params.get(p, "ref")                       # objective.reference, 0 where not given
    E0 = ca.if_else(ref[0] > 0, ref[0], ca.fabs(o0["E"] + hold))     # the magnitude (.nlp)
    J0 = ca.if_else(ref[1] > 0, ref[1], ca.mmax(ca.fabs(o0["jerk"])))
    return E0, J0, hold


def _objective(G: _Graph, blocks: Layout, x: Any, K: Any, T0: Any, times: list[Any], dwell: Any,
               hold: Any, E0: Any) -> tuple[Any, Any]:
    """(f, the whole time [s]): f = K1 E/E0 + K2 Tt/T0 + K3 J of eq. (15), E/E0 from the
    power split (pp - pm = p T0 / E0 at the nodes of each segment, module :mod:`.nlp`), T0
    the initial motion plus the dwells.
    """
    N, S = G.N, len(times)
    pp, pmn = blocks.get(x, "pp"), blocks.get(x, "pm")
    e_norm = hold / E0 + sum(times[k] / T0 * ca.sum2(G.wdm * ca.sum1(leg_weighted(
        G.ce, pp[:, k * N:(k + 1) * N], pmn[:, k * N:(k + 1) * N]))) for k in range(S))
    t_all = _total(times, dwell)
    return K[0] * e_norm + K[1] * t_all / (T0 + ca.sum2(dwell)) + K[2] * blocks.get(x, "J"), t_all


def _reduced_terms(seg: SegmentLayout, spline: ClampedBSpline, G: _Graph, poses: list[Any], dwell: Any,
                   hold: Any, p: Any) -> Any:
    """The reduced problem of the GA and the baselines: z = (free control points, junction
    states, segment times) -> E (node quadrature) [J], Tt [s], J [rad/s^3] and the path (and
    task) groups.
    """
    S, F = seg.segments, seg.junctions
    nz = 3 * sum(seg.free) + 6 * F + S
    z = ca.MX.sym("z", nz)
    zf = ca.reshape(z[:3 * sum(seg.free)], sum(seg.free), 3).T
    zva = ca.reshape(z[3 * sum(seg.free):nz - S], 2 * F, 3).T if F else None
    zt = [z[nz - S + k] for k in range(S)]
    fz = assemble(seg, spline, zf, zva, poses, zt)
    oz = G.plan(fz, zt)
    task_z = [e for _, _, e in _task_rows(seg, fz, zt, dwell).values()] if G.problem.is_task else []
    terms = [oz["E"] + hold, _total(zt, dwell), ca.mmax(ca.fabs(oz["jerk"])), ca.vertcat(*G.path(oz), *task_z)]
    return ca.Function("terms", [z, p], terms, ["z", "p"], ["E", "Tt", "J", "path"])


#: The path-constraint groups, in the order of :meth:`_Graph.path`.
PATH = ("torque", "stroke", "reach", "velocity", "acceleration", "jerk_limit", *MOTOR_GROUPS)


def _path_shapes(problem: Problem, Nc: int, n: int) -> list[tuple[int, int]]:
    """(rows, columns per segment) of each path group that exists."""
    shapes = [(3, Nc), (3, Nc), (2, Nc), (3, Nc), (3, Nc), (3, n - 3)]
    return shapes + ([(3, Nc)] * 3 if problem.actuators is not None else [])
