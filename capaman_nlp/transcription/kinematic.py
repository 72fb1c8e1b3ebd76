"""The kinematic transcription: the NLP of a problem whose objective has no energy term.

When K1 = 0 (minimum time, or time and jerk), f = K2 Tt/T0 + K3 J/J0 depends on the
trajectory alone, and only the dynamic *limits* (torques, strokes, reach, motor limits)
involve the machine. This NLP leaves those rows out, and with them the power split and
every per-node evaluation of the dynamics: what remains (the crank box on the control
points, the jerk epigraph, the rate, acceleration and jerk limits, a task's rows) is a
small graph of the control points and the segment times that IPOPT evaluates as SX.

Leaving rows out relaxes the problem, so the plan must be checked: the planner verifies
it on the fine grid of the full model (torques, strokes, reach and motors included) and,
when one of those limits is broken, solves the full NLP from it
(:class:`capaman_nlp.planning.planner.Planner`). A relaxed optimum that satisfies the
left-out limits is an optimum of the full problem with their multipliers zero, so the
answer is the full transcription's (to IPOPT's tolerance).

The layout is the full NLP's with zero columns in the groups and blocks left out
(``pp``, ``pm``, ``power``, ``torque``, ``stroke``, ``reach``, the motor groups), so every
consumer of :class:`~.nlp.NLP` (bounds, pins, active limits, the GA) reads it unchanged.
The energy E is still reported: ``metrics``, ``energies`` and ``terms`` evaluate it by the
node quadrature of the full model, outside IPOPT's graph.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ProblemError
from ..model.dynamics import check_model
from ..problem import Problem
from .build import (
    combine,
    decision_blocks,
    discretisation,
    energy_functions,
    reduced_plan,
    references,
    task_poses,
    task_rows,
    total_time,
)
from .graphs import PATH, MachineGraph, hold_energies, machine_graph, machines, rowmajor
from .layout import Layout
from .nlp import NLP
from .parameters import bounds, machine_sets, parameter_layout, parameter_values
from .scaling import per_leg
from .segments import SegmentLayout, assemble

#: The path groups the kinematic NLP keeps; the others have zero columns.
KEPT = ("velocity", "acceleration", "jerk_limit")


def kinematic_eligible(problem: Problem) -> bool:
    """Whether ``problem`` may be transcribed kinematically: its energy weight K1 is 0."""
    return problem.objective.weights[0] == 0.0


def _kinematics(G: MachineGraph, cp: Any, T: Any) -> dict[str, Any]:
    """One segment's scaled rate and acceleration rows at the constraint points and its
    jerks per span (raw [rad/s^3] and scaled), from the control points alone.
    """
    dal, ddal = ca.mtimes(cp, G.A[1]) / T, ca.mtimes(cp, G.A[2]) / T**2
    jerk = ca.mtimes(cp, G.D3.T) / T**3
    sc = G.scales
    return {
        "velocity": per_leg(dal, sc["velocity"]),
        "acceleration": per_leg(ddal, sc["acceleration"]),
        "jerk_limit": per_leg(jerk, sc["jerk_limit"]),
        "jerk": jerk,
    }


def _rows(kin: list[dict[str, Any]], motors: bool) -> dict[str, Any]:
    """The path groups in the order of :data:`.graphs.PATH`: the kept ones over the segments,
    the others empty (of the symbols' type, SX or MX).
    """
    groups = [g for g in PATH if motors or g not in ("current", "voltage", "motor_torque")]
    kind = type(kin[0]["jerk"])
    out = {}
    for g in groups:
        rows = 2 if g == "reach" else 3
        out[g] = (rows, ca.horzcat(*[k[g] for k in kin])) if g in KEPT else (rows, kind(rows, 0))
    return out


def build_kinematic_nlp(
    problem: Problem,
    model: str = "complete",
    *,
    nodes_per_span: int | None = None,
    hessian: str = "limited-memory",
    compiled: bool = True,
) -> NLP:
    """The kinematic NLP of ``problem`` (module doc); ``model`` is the dynamic model of the
    reported energy and of the fine-grid check. Raises unless K1 = 0.

    IPOPT's f and g are built on SX symbols (a few hundred scalar operations, evaluated
    without MX's call overhead and without expanding an MX graph when the solver is
    made); the reporting functions call that SX core from MX symbols, beside the node
    map of the full model for E.
    """
    check_model(model)
    if not kinematic_eligible(problem):
        raise ProblemError(
            "objective.weights.0",
            problem.objective.weights[0],
            "the kinematic transcription needs K1 = 0 (no energy term)",
        )
    problem, spline, u, w, uc = discretisation(problem, nodes_per_span)
    seg = SegmentLayout.of(
        spline.n,
        [pt.rest for pt in problem.task_points],
        problem.trajectory.fixed_ends,
        problem.trajectory.cycle,
        problem.trajectory.run_in_periods,
    )
    S, task = seg.segments, problem.is_task
    K, sets = len(problem.machines), machine_sets(problem)
    blocks, params = (
        decision_blocks(seg, 0, 0, "nominal"),
        parameter_layout(spline.n, S if task else 1, K),
    )
    pm = ca.MX.sym("p", params.size)
    G, is_compiled = machine_graph(problem, model, spline, uc, w, params, pm, hessian, compiled)
    x, p = ca.SX.sym("x", blocks.size), ca.SX.sym("p", params.size)
    core = _core(G, seg, spline, blocks, params, x, p, task)
    groups = core["groups"]
    lbx, ubx, lbg, ubg = bounds(problem, blocks, groups, G.scales)
    funcs = _functions(G, seg, spline, blocks, params, pm, core, sets, K)
    nlp = NLP(
        problem=problem,
        model=model,
        spline=spline,
        nodes=u,
        weights=w,
        points=uc,
        x=x,
        p=p,
        f=core["f"],
        g=core["g"],
        blocks=blocks,
        params=params,
        groups=groups,
        lbx=lbx,
        ubx=ubx,
        lbg=lbg,
        ubg=ubg,
        x0=np.zeros(blocks.size),
        p0=parameter_values(problem, params),
        scales=G.scales,
        hessian=hessian,
        funcs=funcs,
        compiled=is_compiled,
        segments=seg,
        machines=tuple(name for name, _ in problem.machines),
        kinematic=True,
    )
    nlp.x0 = nlp.pack(*nlp.initial_plan(problem))
    return nlp


def _core(
    G: MachineGraph,
    seg: SegmentLayout,
    spline: Any,
    blocks: Layout,
    params: Layout,
    x: Any,
    p: Any,
    task: bool,
) -> dict[str, Any]:
    """IPOPT's part, on the symbols ``x``, ``p`` (SX): f = K2 Tt/T0 + K3 J, the groups and g,
    and what the reporting functions need (the control points, the whole time, J0).
    """
    S, F, n = seg.segments, seg.junctions, spline.n
    poses, dwell = task_poses(params, p, S, task)
    va, Tv = (blocks.get(x, "va") if F else None), blocks.get(x, "Tt")
    times = [Tv[k] for k in range(S)]
    full = assemble(seg, spline, blocks.get(x, "cp"), va, poses, times)
    kin = [_kinematics(G, cp, T) for cp, T in zip(full, times)]
    T0, Kw, cp0, ref = (
        params.get(p, "T0"),
        params.get(p, "K"),
        params.get(p, "cp0"),
        params.get(p, "ref"),
    )
    T0s = params.get(p, "T0s") if task else T0
    J0 = ca.if_else(
        ref[1] > 0,
        ref[1],
        ca.mmax(
            ca.fabs(
                ca.horzcat(
                    *[_kinematics(G, cp0[:, k * n : (k + 1) * n], T0s[k])["jerk"] for k in range(S)]
                )
            )
        ),
    )
    jerk = ca.horzcat(*[k["jerk"] for k in kin]) / J0
    t_all = total_time(times, dwell)
    f = Kw[1] * t_all / (T0 + ca.sum2(dwell)) + Kw[2] * blocks.get(x, "J")
    groups, g = _constraints(
        blocks,
        x,
        jerk,
        kin,
        task_rows(seg, full, times, dwell) if task else {},
        G.problem.actuators is not None,
    )
    z = ca.vertcat(rowmajor(blocks.get(x, "cp")), rowmajor(va) if F else ca.SX(0, 1), Tv.T)
    outs = ca.Function(
        "kinematic_core", [x, p], [f, t_all, ca.mmax(ca.fabs(jerk)), J0, ca.horzcat(*full), z]
    )
    return {"f": f, "g": g, "groups": groups, "outs": outs}


def _functions(
    G: MachineGraph,
    seg: SegmentLayout,
    spline: Any,
    blocks: Layout,
    params: Layout,
    pm: Any,
    core: dict[str, Any],
    sets: dict[str, tuple[int, ...]],
    K: int,
) -> dict[str, ca.Function]:
    """The NLP's numeric functions (:class:`~.nlp.NLP`'s ``funcs``) on MX symbols: the SX
    core's outputs, and E of every machine by the full model's node quadrature.
    """
    S, F, task = seg.segments, seg.junctions, G.problem.is_task
    xm = ca.MX.sym("x", blocks.size)
    f, t_all, jmax, J0, cps, z = core["outs"](xm, pm)
    poses, dwell = task_poses(params, pm, S, task)
    va, Tv = (blocks.get(xm, "va") if F else None), blocks.get(xm, "Tt")
    times = [Tv[k] for k in range(S)]
    full = assemble(seg, spline, blocks.get(xm, "cp"), va, poses, times)
    graphs = machines(G, params, pm, K)
    E0, _, holds = references(
        [graphs[k] for k in sets["energy"]], params, pm, spline.n, S, poses, dwell
    )
    energies = [
        o["E"] + h
        for o, h in zip(
            [Gk.plan(full, times) for Gk in graphs], hold_energies(graphs, poses, dwell, task)
        )
    ]
    return {
        "terms": _terms(seg, spline, G, poses, dwell, pm, (graphs, holds, sets)),
        "control_points": ca.Function("control_points", [xm, pm], [cps]),
        "lifted": ca.Function("lifted", [xm, pm], [jmax, ca.MX(0, 1)]),
        **energy_functions(
            xm, pm, [f, t_all, jmax * J0, E0, J0], energies, [], sets, G.problem.objective.scenarios
        ),
        "z_of_x": ca.Function("z_of_x", [xm], [core["outs"](xm, ca.MX.zeros(params.size))[5]]),
    }


def _constraints(
    blocks: Layout,
    x: Any,
    jerk: Any,
    kin: list[dict[str, Any]],
    extra: dict[str, Any],
    motors: bool,
) -> tuple[Layout, Any]:
    """(layout, g): the full NLP's groups in its order, the left-out ones empty; ``extra``
    a task's rows (:func:`.build.task_rows`).
    """
    Jv = blocks.get(x, "J")
    parts = {
        "power": (3, 0, type(jerk)(0, 1)),
        "jerk": (6, jerk.shape[1], ca.vertcat(rowmajor(jerk - Jv), rowmajor(-jerk - Jv))),
        **{g: (r, m.shape[1], rowmajor(m)) for g, (r, m) in _rows(kin, motors).items()},
        **extra,
    }
    return Layout.of({k: (r, c) for k, (r, c, _) in parts.items()}), ca.vertcat(
        *[e for _, _, e in parts.values()]
    )


def _terms(
    seg: SegmentLayout,
    spline: Any,
    G: MachineGraph,
    poses: list[Any],
    dwell: Any,
    p: Any,
    energies_of: tuple[list[MachineGraph], list[Any], dict[str, tuple[int, ...]]],
) -> ca.Function:
    """The reduced problem (the GA's): z -> E [J] (the full model's, by the node
    quadrature, for the report), Tt [s], J [rad/s^3] and the kept path groups (and the
    task groups), in the kinematic NLP's row order.
    """
    graphs, holds, sets = energies_of
    z, fz, zt = reduced_plan(seg, spline, poses)
    kin = [_kinematics(G, cp, T) for cp, T in zip(fz, zt)]
    plans = [Gk.plan(fz, zt) for Gk in graphs]
    energy = combine(
        [plans[k]["E"] + h for k, h in zip(sets["energy"], holds)], G.problem.objective.scenarios
    )
    task_z = [e for _, _, e in task_rows(seg, fz, zt, dwell).values()] if G.problem.is_task else []
    rows = [rowmajor(m) for _, m in _rows(kin, G.problem.actuators is not None).values()]
    J = ca.mmax(ca.fabs(ca.horzcat(*[k["jerk"] for k in kin])))
    return ca.Function(
        "terms",
        [z, p],
        [energy, total_time(zt, dwell), J, ca.vertcat(*rows, *task_z)],
        ["z", "p"],
        ["E", "Tt", "J", "path"],
    )
