"""Building the full NLP (:func:`build_nlp`) from its steps; the NLP itself and the maths
are in :mod:`.nlp`, the per-machine graph of a plan in :mod:`.graphs`.

A single move is one segment; a task has S segments (:mod:`.segments`), each with its
own time T_k, evaluated by the same per-node map. Every per-segment quantity is
concatenated along columns, segment after segment, so each constraint group keeps one
row per leg.

The steps, in the order :func:`build_nlp` takes them: the discretisation
(:func:`discretisation`), the decision vector's blocks (:func:`decision_blocks`) and the
parameters, the task's poses and dwells (:func:`task_poses`), every machine's graph
(:func:`.graphs.machine_graph`, :func:`.graphs.machines`), E0 and J0 of the initial plan
(:func:`references`, the scenarios' energy by :func:`combine`), the objective
(:func:`_objective`, the whole time by :func:`total_time`), the constraint groups
(:func:`_constraints`, a task's by :func:`task_rows`), the reporting functions
(:func:`energy_functions`) and the GA's reduced problem (:func:`reduced_plan`,
:func:`_reduced_terms`). The kinematic transcription (:mod:`.kinematic`) shares the public
steps.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ProblemError
from ..model.bspline import ClampedBSpline
from ..model.dynamics import check_model
from ..problem import Problem
from .graphs import (
    PATH,
    MachineGraph,
    hold_energies,
    machine_graph,
    machines,
    path_rows,
    path_shapes,
    rowmajor,
)
from .layout import Layout
from .motors import leg_weighted
from .nlp import NLP
from .parameters import bounds, machine_sets, parameter_layout, parameter_values
from .segments import SegmentLayout, assemble, derived_points


def build_nlp(
    problem: Problem,
    model: str = "complete",
    *,
    nodes_per_span: int | None = None,
    hessian: str = "exact",
    compiled: bool = True,
) -> NLP:
    """Build the NLP of ``problem`` (see :mod:`.nlp`).

    Args:
        problem: validated problem; model: ``"simplified"`` or ``"complete"``;
        nodes_per_span: Gauss-Legendre nodes per knot span (default from the problem);
        hessian: ``"exact"`` or ``"limited-memory"`` (stored for the solver).

    Returns:
        :class:`NLP` with symbols, bounds, parameters and the initial guess.

    The steps (module doc of :mod:`.nlp`): the discretisation, the variables and parameters,
    the per-node graph of every machine (:func:`.graphs.machines`; one without scenarios),
    E0 and J0 of the initial plan (:func:`references`), the objective (:func:`_objective`),
    the scaled constraint groups and their bounds, the GA's reduced problem
    (:func:`_reduced_terms`).
    """
    check_model(model)
    if hessian not in ("exact", "limited-memory"):
        raise ProblemError("hessian", hessian, "must be 'exact' or 'limited-memory'")
    problem, spline, u, w, uc = discretisation(problem, nodes_per_span)
    n, N = spline.n, len(u)
    seg = SegmentLayout.of(
        n,
        [pt.rest for pt in problem.task_points],
        problem.trajectory.fixed_ends,
        problem.trajectory.cycle,
        problem.trajectory.run_in_periods,
    )
    S, F, task = seg.segments, seg.junctions, problem.is_task
    K, mode, sets = len(problem.machines), problem.objective.scenarios, machine_sets(problem)
    blocks, params = (
        decision_blocks(seg, N, len(sets["energy"]), mode),
        parameter_layout(n, S if task else 1, K),
    )
    x, p = ca.MX.sym("x", blocks.size), ca.MX.sym("p", params.size)
    poses, dwell = task_poses(params, p, S, task)
    G, is_compiled = machine_graph(problem, model, spline, uc, w, params, p, hessian, compiled)
    graphs = machines(G, params, p, K)
    va, Tv = (blocks.get(x, "va") if F else None), blocks.get(x, "Tt")
    times = [Tv[k] for k in range(S)]
    full = assemble(seg, spline, blocks.get(x, "cp"), va, poses, times)
    E0, J0, holds = references([graphs[k] for k in sets["energy"]], params, p, n, S, poses, dwell)
    outs = [Gk.plan(full, times) for Gk in graphs]
    o, T0 = outs[0], params.get(p, "T0")
    f, t_all, e_norm = _objective(G, blocks, x, params.get(p, "K"), T0, times, dwell, holds, E0)
    jerk, pw = o["jerk"] / J0, ca.horzcat(*[outs[k]["pw"] for k in sets["energy"]])
    energies = [q["E"] + h for q, h in zip(outs, hold_energies(graphs, poses, dwell, task))]
    extra = {
        **(task_rows(seg, full, times, dwell) if task else {}),  # the worst energy's epigraph rows
        **(
            {"worst": (1, len(e_norm), ca.vertcat(*e_norm) - blocks.get(x, "Ew"))}
            if mode == "worst"
            else {}
        ),
    }
    groups, g = _constraints(
        G,
        outs,
        blocks.get(x, "pp") - blocks.get(x, "pm") - pw * T0 / E0,
        jerk,
        blocks.get(x, "J"),
        extra,
        len(uc),
        n,
    )
    lbx, ubx, lbg, ubg = bounds(problem, blocks, groups, G.scales)
    funcs = {
        "terms": _reduced_terms(seg, spline, graphs, poses, dwell, holds, p, sets),
        "control_points": ca.Function("control_points", [x, p], [ca.horzcat(*full)]),
        "lifted": ca.Function("lifted", [x, p], [ca.mmax(ca.fabs(jerk)), rowmajor(pw * T0 / E0)]),
        **energy_functions(
            x, p, [f, t_all, ca.mmax(ca.fabs(jerk)) * J0, E0, J0], energies, e_norm, sets, mode
        ),
        "z_of_x": ca.Function(
            "z_of_x",
            [x],
            [ca.vertcat(rowmajor(blocks.get(x, "cp")), rowmajor(va) if F else ca.MX(0, 1), Tv.T)],
        ),
    }
    nlp = NLP(
        problem=problem,
        model=model,
        spline=spline,
        nodes=u,
        weights=w,
        points=uc,
        x=x,
        p=p,
        f=f,
        g=g,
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
    )
    nlp.x0 = nlp.pack(*nlp.initial_plan(problem))
    return nlp


def discretisation(
    problem: Problem, nodes_per_span: int | None
) -> tuple[Problem, ClampedBSpline, Any, Any, Any]:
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


def decision_blocks(seg: SegmentLayout, N: int, Ke: int, mode: str) -> Layout:
    """The decision vector's blocks (module doc of :mod:`.nlp`): the power split at the N
    nodes of every segment of each of the Ke machines whose energy enters f, the
    junction states of a task, the worst energy's epigraph variable.
    """
    S, F = seg.segments, seg.junctions
    shapes = {
        "cp": (3, sum(seg.free)),
        "Tt": (1, S),
        "J": (1, 1),
        "pp": (3, Ke * S * N),
        "pm": (3, Ke * S * N),
    }
    return Layout.of(
        {
            **shapes,
            **({"va": (3, 2 * F)} if F else {}),
            **({"Ew": (1, 1)} if mode == "worst" else {}),
        }
    )


def task_poses(params: Layout, p: Any, S: int, task: bool) -> tuple[list[Any], Any]:
    """(the task's points start, via..., end as (3, 1) parameters [rad], the dwells [s]
    (1, S + 1)) from the parameter vector ``p`` (SX or MX); a single move (``task`` false)
    has its start and end and one structurally zero dwell.
    """
    start, end = params.get(p, "start").T, params.get(p, "end").T
    poses = [start] + ([params.get(p, "via")[k, :].T for k in range(S - 1)] if task else []) + [end]
    return poses, params.get(p, "dwell") if task else type(p)(
        1, 1
    )  # a single move: no dwell (0); SX or MX


def references(
    graphs: list[MachineGraph], params: Layout, p: Any, n: int, S: int, poses: list[Any], dwell: Any
) -> tuple[Any, Any, list[Any]]:
    """(E0 [J], J0 [rad/s^3], holds [J]): the energy (of ``objective.scenarios``, over the
    machines of ``graphs``) and peak jerk of the initial plan, whose control points and
    segment times are parameters (objective.reference where given), and each machine's
    energy of holding a task's stops.
    """
    task = "T0s" in params.entries  # a task: its initial segment times are parameters
    cp0 = params.get(p, "cp0")
    T0s = params.get(p, "T0s") if task else params.get(p, "T0")
    plan0 = ([cp0[:, k * n : (k + 1) * n] for k in range(S)], [T0s[k] for k in range(S)])
    o0 = [Gk.plan(*plan0) for Gk in graphs]
    holds = hold_energies(graphs, poses, dwell, task)
    ref = params.get(p, "ref")  # objective.reference, 0 where not given
    e0 = combine([q["E"] + h for q, h in zip(o0, holds)], graphs[0].problem.objective.scenarios)
    E0 = ca.if_else(ref[0] > 0, ref[0], ca.fabs(e0))  # the magnitude (.nlp)
    J0 = ca.if_else(ref[1] > 0, ref[1], ca.mmax(ca.fabs(o0[0]["jerk"])))
    return E0, J0, holds


def combine(energies: list[Any], mode: str) -> Any:
    """The energy of ``objective.scenarios`` from every machine's: the nominal (the first),
    the worst (largest) or the mean.
    """
    if mode == "worst":
        return ca.mmax(ca.vertcat(*energies))
    if mode == "mean":
        return sum(energies[1:], energies[0]) / len(energies)
    return energies[0]


def _objective(
    G: MachineGraph,
    blocks: Layout,
    x: Any,
    K: Any,
    T0: Any,
    times: list[Any],
    dwell: Any,
    holds: list[Any],
    E0: Any,
) -> tuple[Any, Any, list[Any]]:
    """(f, the whole time [s], E_k/E0 of each machine whose energy enters f): f = K1 E/E0 +
    K2 Tt/T0 + K3 J of eq. (15), E/E0 from the power split (pp - pm = p T0 / E0 at the nodes
    of each segment and machine, module :mod:`.nlp`), T0 the initial motion plus the dwells.
    E is the nominal machine's, the mean over the machines, or the worst: the epigraph
    variable Ew >= E_k/E0 (rows ``worst``).
    """
    N, S = G.N, len(times)
    pp, pmn = blocks.get(x, "pp"), blocks.get(x, "pm")

    def e_norm(m: int) -> Any:
        cols = [slice((m * S + k) * N, (m * S + k + 1) * N) for k in range(S)]
        return holds[m] / E0 + sum(
            times[k]
            / T0
            * ca.sum2(G.wdm * ca.sum1(leg_weighted(G.ce, pp[:, cols[k]], pmn[:, cols[k]])))
            for k in range(S)
        )

    e = [e_norm(m) for m in range(pp.shape[1] // (S * N))]
    mode = G.problem.objective.scenarios
    energy = blocks.get(x, "Ew") if mode == "worst" else combine(e, mode)
    t_all = total_time(times, dwell)
    return (
        K[0] * energy + K[1] * t_all / (T0 + ca.sum2(dwell)) + K[2] * blocks.get(x, "J"),
        t_all,
        e,
    )


def total_time(times: list[Any], dwell: Any) -> Any:
    """The whole time [s]: the segment times and every dwell (none for a single move)."""
    return sum(times[1:], times[0]) + ca.sum2(dwell)


def _constraints(
    G: MachineGraph,
    outs: list[dict[str, Any]],
    split: Any,
    jerk: Any,
    Jv: Any,
    extra: dict[str, Any],
    Nc: int,
    n: int,
) -> tuple[Layout, Any]:
    """(layout, g) of the constraint groups, in order: the power split (``split`` = pp - pm -
    p T0/E0 = 0 at the nodes), the jerk epigraph (+-jerk/J0 - J <= 0 per span), the scaled
    path groups at the ``Nc`` constraint points of each segment of each machine (``outs``,
    one plan's outputs per machine), a task's rows and the worst-energy epigraph.
    """
    S = outs[0]["jerk"].shape[1] // (n - 3)  # segments of n - 3 spans each
    sets = machine_sets(G.problem)
    graphs = [G] * len(outs)  # path() only scales: one graph serves
    parts = {
        "power": (3, split.shape[1], rowmajor(split)),
        "jerk": (2 * 3, S * (n - 3), ca.vertcat(rowmajor(jerk - Jv), rowmajor(-jerk - Jv))),
        **{
            k: v for k, v in extra.items() if k == "worst"
        },  # before the path: terms' rows follow torque
        **{
            g: (r, len(sets[g]) * S * c, e)
            for g, (r, c), e in zip(
                PATH, path_shapes(G.problem, Nc, n), path_rows(graphs, outs, sets)
            )
        },
        **{k: v for k, v in extra.items() if k != "worst"},
    }
    return Layout.of({k: (r, c) for k, (r, c, _) in parts.items()}), ca.vertcat(
        *[e for _, _, e in parts.values()]
    )


def task_rows(seg: SegmentLayout, full: list[Any], times: list[Any], dwell: Any) -> dict[str, Any]:
    """Task-only groups: derived control points in the crank box [rad], the passage time of
    every inner point [s] (segment times and earlier dwells), the task's total time [s];
    a run-in plan's ``period`` rows, each repeated segment's free control points [rad] and
    time [s] minus those of its first occurrence (= 0: with the shared junction states, the
    periods are one periodic cycle; the fixed points then agree by construction).
    """
    S = seg.segments
    hull = derived_points(seg, full)
    passage = [sum(times[:j]) + ca.sum2(dwell[:, :j]) for j in range(1, S)]
    rows = {
        "hull": (3, hull.shape[1], rowmajor(hull)),
        "window": (1, S - 1, ca.vertcat(*passage)),  # a task has S >= 2
        "task_time": (1, 1, total_time(times, dwell)),
    }
    if seg.repeats:
        free = [slice(a, seg.n - b) for a, b in seg.ends]
        diff = [
            ca.vertcat(rowmajor(full[k][:, free[k]] - full[j][:, free[j]]), times[k] - times[j])
            for k, j in seg.repeats
        ]
        rows["period"] = (1, sum(3 * seg.free[k] + 1 for k, _ in seg.repeats), ca.vertcat(*diff))
    return rows


def energy_functions(
    x: Any,
    p: Any,
    terms: list[Any],
    energies: list[Any],
    e_norm: list[Any],
    sets: dict[str, tuple[int, ...]],
    mode: str,
) -> dict[str, ca.Function]:
    """``metrics`` (f, E of ``objective.scenarios`` [J], Tt [s], J [rad/s^3], E0, J0 from
    ``terms`` = [f, Tt, J, E0, J0]), every machine's ``energies`` [J] and the ``epigraph``
    values E_k/E0 of the machines whose energy enters f, as functions of (x, p).
    """
    f, t_all, J, E0, J0 = terms
    E = combine([energies[k] for k in sets["energy"]], mode)
    return {
        "metrics": ca.Function(
            "metrics",
            [x, p],
            [f, E, t_all, J, E0, J0],
            ["x", "p"],
            ["f", "E", "Tt", "J", "E0", "J0"],
        ),
        "energies": ca.Function("energies", [x, p], [ca.vertcat(*energies)], ["x", "p"], ["E"]),
        "epigraph": ca.Function("epigraph", [x, p], [ca.vertcat(*e_norm)]),
    }


def reduced_plan(
    seg: SegmentLayout, spline: ClampedBSpline, poses: list[Any]
) -> tuple[Any, list[Any], list[Any]]:
    """(z, the full control points of every segment, the segment times) of the reduced
    vector z = (free control points, junction states, segment times), an MX symbol.
    """
    S, F = seg.segments, seg.junctions
    nz = 3 * sum(seg.free) + 6 * F + S
    z = ca.MX.sym("z", nz)
    zf = ca.reshape(z[: 3 * sum(seg.free)], sum(seg.free), 3).T
    zva = ca.reshape(z[3 * sum(seg.free) : nz - S], 2 * F, 3).T if F else None
    zt = [z[nz - S + k] for k in range(S)]
    return z, assemble(seg, spline, zf, zva, poses, zt), zt


def _reduced_terms(
    seg: SegmentLayout,
    spline: ClampedBSpline,
    graphs: list[MachineGraph],
    poses: list[Any],
    dwell: Any,
    holds: list[Any],
    p: Any,
    sets: dict[str, tuple[int, ...]],
) -> Any:
    """The reduced problem of the GA and the baselines: z = (free control points, junction
    states, segment times) -> E (node quadrature, of ``objective.scenarios``) [J], Tt [s],
    J [rad/s^3] and the path groups of every machine (and the task groups).
    """
    z, fz, zt = reduced_plan(seg, spline, poses)
    oz = [Gk.plan(fz, zt) for Gk in graphs]
    task_z = (
        [e for _, _, e in task_rows(seg, fz, zt, dwell).values()]
        if graphs[0].problem.is_task
        else []
    )
    energy = combine(
        [oz[k]["E"] + h for k, h in zip(sets["energy"], holds)],
        graphs[0].problem.objective.scenarios,
    )
    terms = [
        energy,
        total_time(zt, dwell),
        ca.mmax(ca.fabs(oz[0]["jerk"])),
        ca.vertcat(*path_rows(graphs, oz, sets), *task_z),
    ]
    return ca.Function("terms", [z, p], terms, ["z", "p"], ["E", "Tt", "J", "path"])
