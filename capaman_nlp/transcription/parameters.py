"""The numbers of a problem in a built NLP: parameter vector and bounds.

Everything a sweep changes (model parameters, start/end, weights, T0, energy mode, the
initial control points) is a parameter; every limit is a bound. So one built NLP (and
one solver) serves a whole sweep, and these two functions are all that maps a problem
onto it.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ProblemError
from ..model.actuators import N_ACTUATOR
from ..model.machine import N_PARAM
from ..problem import Problem
from ..problem.task import MIN_SEGMENT_TIME
from .layout import Layout

#: (c+, c-) of the mechanical energy modes; ``electrical`` has (1, -eta) per leg.
ENERGY_COEFFS = {"absolute": (1.0, 1.0), "positive": (1.0, 0.0), "signed": (1.0, -1.0)}
#: Constraint groups of the motor limits (present when the problem has actuators).
MOTOR_GROUPS = ("current", "voltage", "motor_torque")
REACH_MARGIN = 1e-6  # the poses must exist with a little room: sqrt(0) has no derivative


def task_structure(problem: Problem) -> tuple[int, tuple[bool, ...], bool]:
    """(segments, rest flags of the points, cycle): what fixes the shape of a task's NLP.
    A single move is ``(1, (True, True), False)``.
    """
    return problem.segments, tuple(pt.rest for pt in problem.task_points), problem.trajectory.cycle


#: The path groups that depend on the machine's link lengths (and its stroke), and those
#: that depend on no machine parameter (imposed once, on the nominal machine's rows).
GEOMETRIC = ("stroke", "reach")
KINEMATIC_GROUPS = ("velocity", "acceleration", "jerk_limit")


def machine_sets(problem: Problem) -> dict[str, tuple[int, ...]]:
    """The machines (indices into ``problem.machines``) each path group and the energy term
    are imposed on. A scenario adds rows only where it can differ from the nominal: the
    stroke and reach rows where it changes ``geometry.*``, the torque and motor rows where
    it changes anything but the stroke, none to the kinematic groups (so a repeated
    machine adds no repeated rows, whose multipliers would not be unique). The energy
    term takes the nominal machine, the distinct dynamics (``worst``) or every scenario
    as listed (``mean``). Decided by the keys a scenario changes, not their values, so a
    sweep over scenario values keeps the NLP's structure.
    """
    changed = [
        [k for k, _ in sc.changes]
        for sc in (problem.scenarios.entries if problem.scenarios else ())
    ]
    geo = (0,) + tuple(
        i + 1 for i, keys in enumerate(changed) if any(k.startswith("geometry.") for k in keys)
    )
    dyn = (0,) + tuple(
        i + 1 for i, keys in enumerate(changed) if any(k != "geometry.stroke" for k in keys)
    )
    energy = {"nominal": (0,), "worst": dyn, "mean": tuple(range(len(problem.machines)))}
    sets = {
        g: geo if g in GEOMETRIC else (0,) if g in KINEMATIC_GROUPS else dyn
        for g in ("torque", *GEOMETRIC, *KINEMATIC_GROUPS, *MOTOR_GROUPS)
    }
    return {**sets, "energy": energy[problem.objective.scenarios]}


def check_compatible(problem: Problem, built: Problem) -> None:
    """Raise unless ``problem`` has the structure of ``built``, the problem an NLP was built
    for: the spline, the boundary, the motors or none, the task structure, the nodes.
    """
    t, b = problem.trajectory, built.trajectory
    if (t.control_points, t.degree) != (b.control_points, b.degree):
        raise ProblemError(
            "trajectory.control_points",
            t.control_points,
            f"the NLP was built for n={b.control_points}, degree={b.degree}",
        )
    if t.boundary != b.boundary:
        raise ProblemError("trajectory.boundary", t.boundary, f"the NLP was built for {b.boundary}")
    if (problem.actuators is None) != (built.actuators is None):
        raise ProblemError(
            "actuators",
            "present" if problem.actuators is not None else None,
            f"the NLP was built {'without' if built.actuators is None else 'with'} "
            "an actuator model",
        )
    if task_structure(problem) != task_structure(built):
        raise ProblemError(
            "trajectory.waypoints",
            [w.to_dict() for w in t.waypoints],
            "the NLP was built for another task structure (segments, stops, cycle)",
        )
    if (machine_sets(problem), len(problem.machines)) != (machine_sets(built), len(built.machines)):
        raise ProblemError(
            "scenarios",
            problem.scenarios.to_dict() if problem.scenarios is not None else None,
            f"the NLP was built for {len(built.machines)} machine(s), changing other keys or "
            f"with objective.scenarios = {built.objective.scenarios}",
        )
    if problem.transcription.nodes_per_span != built.transcription.nodes_per_span:
        raise ProblemError(
            "transcription.nodes_per_span",
            problem.transcription.nodes_per_span,
            "differs from the built NLP",
        )


def parameter_layout(n: int, segments: int = 1, machines: int = 1) -> Layout:
    """Layout of the parameter vector for ``n`` control points per leg and segment; a task
    (``segments`` > 1, or a cycle, which passes its count) adds its inner points ``via``
    (S - 1, 3) [rad], the initial segment times ``T0s`` [s] and the ``dwell`` at each point [s];
    a robust problem (``machines`` > 1) the model and motor parameters of every scenario
    but the nominal, ``scen_model`` (K - 1, 13) and ``scen_act`` (3 (K - 1), 8).
    """
    task = (
        {"via": (segments - 1, 3), "T0s": (1, segments), "dwell": (1, segments + 1)}
        if segments > 1
        else {}
    )
    robust = (
        {"scen_model": (machines - 1, N_PARAM), "scen_act": (3 * (machines - 1), N_ACTUATOR)}
        if machines > 1
        else {}
    )
    return Layout.of(
        {
            "model": (1, N_PARAM),
            "start": (1, 3),
            "end": (1, 3),
            "K": (1, 3),
            "T0": (1, 1),
            "energy": (3, 2),
            "cp0": (3, segments * n),
            "ref": (1, 2),
            "act": (3, N_ACTUATOR),
            "electric": (1, 1),
            **task,
            **robust,
        }
    )


def energy_coefficients(problem: Problem) -> np.ndarray:
    """(3, 2) (c+, c-) per leg: E = integral of sum_i c+_i max(p_i, 0) + c-_i max(-p_i, 0)
    (see :mod:`.nlp`); for ``electrical`` (1, -eta_i), eta the regeneration efficiency.
    """
    mode = problem.objective.energy
    if mode == "electrical":
        assert problem.actuators is not None  # the schema requires them
        return np.stack([np.ones(3), -problem.actuators.efficiency], axis=1)
    return np.tile(ENERGY_COEFFS[mode], (3, 1))


def parameter_values(problem: Problem, layout: Layout) -> np.ndarray:
    """Numeric parameter vector of ``problem`` (layout of :func:`parameter_layout`)."""
    p = np.zeros(layout.size)
    p[layout.slice("model")] = problem.model_parameters
    p[layout.slice("start")] = problem.start_rad
    p[layout.slice("end")] = problem.end_rad
    p[layout.slice("K")] = problem.objective.weights
    p[layout.slice("T0")] = problem.trajectory.initial_time
    p[layout.slice("energy")] = energy_coefficients(problem).ravel()
    if "T0s" in layout.entries:
        pts = problem.task_points
        p[layout.slice("via")] = np.array([pt.alpha for pt in pts[1:-1]]).ravel()
        p[layout.slice("T0s")] = problem.initial_segment_times
        p[layout.slice("dwell")] = problem.dwells
        p[layout.slice("cp0")] = np.hstack(list(problem.initial_task_control_points)).ravel()
    else:
        p[layout.slice("cp0")] = problem.initial_control_points_rad.ravel()
    ref = problem.objective.reference or {}
    p[layout.slice("ref")] = [ref.get("energy", 0.0), ref.get("jerk", 0.0)]
    if problem.actuators is not None:
        p[layout.slice("act")] = problem.actuators.parameters.ravel()
        p[layout.slice("electric")] = float(problem.objective.energy == "electrical")
    if "scen_model" in layout.entries:
        others = [m for _, m in problem.machines[1:]]
        p[layout.slice("scen_model")] = np.concatenate([m.model_parameters for m in others])
        if (
            problem.actuators is not None
        ):  # a scenario has the nominal's motors, some values changed
            p[layout.slice("scen_act")] = np.concatenate(
                [np.ravel(m.actuators.parameters) for m in others if m.actuators is not None]
            )
    return p


def bounds(
    problem: Problem, blocks: Layout, groups: Layout, scales: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(lbx, ubx, lbg, ubg) of ``problem``: every limit enters here, never in the graph."""
    inf = np.inf
    lbx, ubx = np.full(blocks.size, -inf), np.full(blocks.size, inf)
    lbg, ubg = np.zeros(groups.size), np.zeros(groups.size)
    lim = problem.alpha_limits_rad
    nfree = blocks.entries["cp"][1][1]
    lbx[blocks.slice("cp")] = np.repeat(lim[:, 0], nfree)
    ubx[blocks.slice("cp")] = np.repeat(lim[:, 1], nfree)
    if (
        "task_time" in groups.entries
    ):  # a task: each segment at least 1 ms, the whole within limits.time
        lbx[blocks.slice("Tt")], ubx[blocks.slice("Tt")] = MIN_SEGMENT_TIME, problem.limits.time[1]
        lbg[groups.slice("task_time")], ubg[groups.slice("task_time")] = problem.limits.time
        pts = problem.task_points[1:-1]
        lbg[groups.slice("window")] = [pt.window[0] for pt in pts]
        ubg[groups.slice("window")] = [pt.window[1] for pt in pts]
        cols = groups.entries["hull"][1][1]
        lbg[groups.slice("hull")] = np.repeat(lim[:, 0], cols)
        ubg[groups.slice("hull")] = np.repeat(lim[:, 1], cols)
    else:
        lbx[blocks.slice("Tt")], ubx[blocks.slice("Tt")] = problem.limits.time
    for name in ("J", "pp", "pm"):
        lbx[blocks.slice(name)] = 0.0
    lbg[groups.slice("jerk")] = -inf  # +-D3 p / (Tt^3 J0) - J <= 0
    N = groups.entries["torque"][1][1]
    tq = problem.torque_limits / scales["torque"][:, None]
    lbg[groups.slice("torque")] = np.repeat(tq[:, 0], N)
    ubg[groups.slice("torque")] = np.repeat(tq[:, 1], N)
    N = groups.entries["stroke"][1][1]
    strokes = np.array(
        [problem.machines[k][1].geometry.stroke for k in machine_sets(problem)["stroke"]]
    )  # (K, 2) m
    per = N // len(strokes)  # the columns of one machine (each leg's row)
    lbg[groups.slice("stroke")] = np.tile(np.repeat(strokes[:, 0], per), 3) / np.repeat(
        scales["stroke"], N
    )
    ubg[groups.slice("stroke")] = np.tile(np.repeat(strokes[:, 1], per), 3) / np.repeat(
        scales["stroke"], N
    )
    if "worst" in groups.entries:  # the worst-case energy's epigraph: E_k/E0 - Ew <= 0
        lbg[groups.slice("worst")], ubg[groups.slice("worst")] = -inf, 0.0
    lbg[groups.slice("reach")], ubg[groups.slice("reach")] = REACH_MARGIN, inf
    for group, kind in (
        ("velocity", "velocity"),
        ("acceleration", "acceleration"),
        ("jerk_limit", "jerk"),
    ):
        cols = groups.entries[group][1][1]
        lim = np.repeat(problem.kinematic_limits(kind) / scales[group], cols)
        lbg[groups.slice(group)], ubg[groups.slice(group)] = -lim, lim
    for group in MOTOR_GROUPS:
        if group in groups.entries:
            cols = groups.entries[group][1][1]
            lim = np.repeat(problem.motor_limits(group) / scales[group], cols)
            lbg[groups.slice(group)], ubg[groups.slice(group)] = -lim, lim
    return lbx, ubx, lbg, ubg
