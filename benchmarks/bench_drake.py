"""Minimum time against Drake's KinematicTrajectoryOptimization (SNOPT and IPOPT).

Run: ``python benchmarks/bench_drake.py [--runs 3]`` (needs ``pip install -e '.[bench]'``,
which brings ``drake``); writes the "Drake" section of ``results/benchmarks.md``.

The kinematic minimum-time problem of ``problems/min_time.yaml``: cubic clamped uniform
B-splines with n = 12, 20, 30 control points, v = a = 0 at both ends, |v|, |a|, |j| per leg,
the crank-angle box, Tt in [0.05, 0.5] s, torque limits removed. Drake poses it with
``KinematicTrajectoryOptimization(3, n, spline_order=4)`` (its clamped uniform basis on
[0, 1] is ours), its bounds on the derivative control points (convex hull: conservative)
and a straight-line initial guess of T0 = 0.3 s (ours starts from the same straight line);
solved with SNOPT and with IPOPT, both at Drake's default options. Ours is
``capaman_nlp.solve(problem, "complete", start="initial")`` in-process (linear programs for
this problem, the compiled node library built before timing, every measured call after one
untimed call), and beside it our IPOPT route: ``solve(..., transcription="kinematic")`` and a
built :class:`~capaman_nlp.Planner`'s ``solve()`` alone.

Every plan is checked by the same function on a 10 kHz grid (times t_k of each plan's own
[0, Tt] and Tt itself): Drake's ``BsplineTrajectory`` and its derivatives, ours through
:func:`capaman_nlp.model.bspline.evaluate`; the largest excess over each limit and whether
it is within ``max(1e-6 |bound|, 1e-9)`` (``planning/verify.py``'s tolerance).

Then the torque limits of min_time.yaml (|tau_i| <= 5 N m, complete model): ours with them,
Drake's kinematic plans checked against them, and Drake + SNOPT with a generic (nonlinear)
constraint on the torques at ours' constraint points, the one way KinematicTrajectoryOptimization
can carry them (see the section's text).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import re
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from common import ROOT, publish  # noqa: E402

from capaman_nlp import Planner, Problem, load_problem, solve  # noqa: E402
from capaman_nlp.model import actuator_torques, pose_function  # noqa: E402
from capaman_nlp.model.bspline import ClampedBSpline, evaluate  # noqa: E402
from capaman_nlp.planning.planner import finite_rows  # noqa: E402
from capaman_nlp.planning.verify import limit_excess  # noqa: E402
from capaman_nlp.transcription.compiled import compiled_node_function  # noqa: E402
from capaman_nlp.transcription.lift_pins import LiftPins  # noqa: E402

SIZES = (12, 20, 30)
CHECK_RATE = 10_000.0  # Hz: the checker's grid (the planner's own verification: 1 kHz)
MODEL = "complete"
T = TypeVar("T")


# ----------------------------------------------------------------------------- problems
def kinematic_problem(n: int, torque: bool = False) -> Problem:
    """min_time.yaml with ``n`` control points; its torque limits only with ``torque``."""
    p = load_problem(ROOT / "problems" / "min_time.yaml").replace({"trajectory.control_points": n})
    return p if torque else p.replace({"limits.torque": None})


@dataclass
class Timing:
    """Wall times [s] of repeated calls: median, min, max."""

    times: list[float]

    @property
    def median(self) -> float:
        """The median time [s]."""
        return statistics.median(self.times)

    def cell(self) -> str:
        """'median (min-max)' for a table."""
        return f"{self.median:.3f} ({min(self.times):.3f}-{max(self.times):.3f})"


def timed(fn: Callable[[], T], runs: int, warm: bool = True) -> tuple[Timing, T]:
    """(:class:`Timing` of ``runs`` calls of ``fn``, the last result); one untimed call first."""
    out = fn() if warm else None
    times = []
    for _ in range(max(runs, 1)):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return Timing(times), out  # type: ignore[return-value]


# ----------------------------------------------------------------------------- checker
@dataclass
class Check:
    """Largest excess of a plan over each limit on the grid, in the limit's unit, and its
    ratio to the tolerance max(1e-6 |b|, 1e-9) (passes at <= 1).
    """

    excess: dict[str, float]
    ratio: dict[str, float]
    ends: float  # largest error of the start/end pose [rad] and of v, a there
    torque_peak: float  # max |tau_i| on the grid [N m] (complete model)
    stroke: float  # excess of the slider strokes over the machine's [m] (not in ``ok``:
    #                               ours poses it, Drake's problem has no such constraint)
    grid_points: int

    @property
    def ok(self) -> bool:
        """Every limit within its tolerance and the ends within 1e-9."""
        return all(r <= 1.0 for r in self.ratio.values()) and self.ends <= 1e-9

    def cells(
        self, kinds: tuple[str, ...] = ("velocity", "acceleration", "jerk", "angle")
    ) -> list[str]:
        """Table cells: the excesses of ``kinds``, the ends' error, the verdict."""
        return [_num(self.excess[k]) for k in kinds] + [
            f"{self.ends:.0e}",
            "yes" if self.ok else "**no**",
            _num(self.stroke),
        ]


def _num(x: float) -> str:
    return "0" if x == 0.0 else f"{x:.1e}"


def check_plan(problem: Problem, t: np.ndarray, q: list[np.ndarray], torque: bool = False) -> Check:
    """The check of one plan sampled at ``t``: q = [alpha, alpha', alpha'', alpha'''] (3, N)
    each, rad and rad/s^k. ``torque``: also the problem's torque limits.
    """
    inf = np.full(3, np.inf)
    lim = problem.alpha_limits_rad
    quantities = {
        "velocity": (np.abs(q[1]), -inf, problem.kinematic_limits("velocity")),
        "acceleration": (np.abs(q[2]), -inf, problem.kinematic_limits("acceleration")),
        "jerk": (np.abs(q[3]), -inf, problem.kinematic_limits("jerk")),
        "angle": (q[0], lim[:, 0], lim[:, 1]),
    }
    tau = actuator_torques(problem, q[0], q[1], q[2], MODEL)
    _, _, strokes, reach = pose_function().map(len(t))(q[0], problem.model_parameters)
    strokes = np.where(
        np.asarray(reach).min(axis=0) < 0, np.nan, np.asarray(strokes)
    )  # no pose: fails
    lo, hi = problem.geometry.stroke
    stroke = float(limit_excess(strokes, np.full(3, lo), np.full(3, hi))[0].max())
    if torque:
        tl = problem.torque_limits
        quantities["torque"] = (tau, tl[:, 0], tl[:, 1])
    excess, ratio = {}, {}
    for kind, (v, lo, hi) in quantities.items():
        ex, r = limit_excess(v, lo, hi)
        excess[kind], ratio[kind] = float(ex.max()), float(r.max())
    ends = max(
        np.abs(q[0][:, 0] - problem.start_rad).max(),
        np.abs(q[0][:, -1] - problem.end_rad).max(),
        *(np.abs(q[k][:, j]).max() for k in (1, 2) for j in (0, -1)),
    )
    return Check(excess, ratio, float(ends), float(np.abs(tau).max()), stroke, len(t))


def grid(travel_time: float) -> np.ndarray:
    t = np.arange(0.0, travel_time, 1.0 / CHECK_RATE)
    return np.append(t, travel_time)


def check_ours(
    problem: Problem, control_points: np.ndarray, travel_time: float, torque: bool = False
) -> Check:
    t = grid(travel_time)
    q = evaluate(ClampedBSpline(control_points.shape[1], 3), control_points, travel_time, t)
    return check_plan(problem, t, q, torque)


def drake_samples(traj: Any, t: np.ndarray) -> list[np.ndarray]:
    """[q, q', q'', q'''] (3, N) of a Drake ``BsplineTrajectory`` at ``t``."""
    return [traj.vector_values(t)] + [traj.MakeDerivative(k).vector_values(t) for k in (1, 2, 3)]


def check_drake(problem: Problem, traj: Any, torque: bool = False) -> Check:
    t = grid(traj.end_time())
    return check_plan(problem, t, drake_samples(traj, t), torque)


# ----------------------------------------------------------------------------- Drake
@dataclass
class DrakeRun:
    """One Drake solve: duration, control points (3, n), its trajectory and the verdicts."""

    solver: str
    travel_time: float
    control_points: np.ndarray
    trajectory: Any
    success: bool
    result: str
    build: Timing  # building the program
    solve: Timing  # Solve(prog) alone
    iterations: str
    check: Check
    basis_diff: float  # its control points through our evaluate(), against it
    sizes: dict[str, int]


def drake_program(problem: Problem, torque_points: np.ndarray | None = None) -> tuple[Any, Any]:
    """(KinematicTrajectoryOptimization, its MathematicalProgram) of ``problem``: the duration
    cost, the position/velocity/acceleration/jerk bounds, the duration box, the start and
    end poses with zero path velocity and acceleration there, and the straight-line initial
    guess of T0. ``torque_points``: also the problem's torque limits at these u in [0, 1].
    """
    from pydrake.math import BsplineBasis, KnotVectorType
    from pydrake.planning import KinematicTrajectoryOptimization
    from pydrake.trajectories import BsplineTrajectory

    n = problem.trajectory.control_points
    kto = KinematicTrajectoryOptimization(num_positions=3, num_control_points=n, spline_order=4)
    kto.AddDurationCost(1.0)
    lim = problem.alpha_limits_rad
    kto.AddPositionBounds(lim[:, 0], lim[:, 1])
    for add, kind in (
        (kto.AddVelocityBounds, "velocity"),
        (kto.AddAccelerationBounds, "acceleration"),
        (kto.AddJerkBounds, "jerk"),
    ):
        b = problem.kinematic_limits(kind)
        add(-b, b)
    kto.AddDurationConstraint(*problem.limits.time)
    zero = np.zeros(3)
    for s, pose in ((0.0, problem.start_rad), (1.0, problem.end_rad)):
        kto.AddPathPositionConstraint(pose, pose, s)
        kto.AddPathVelocityConstraint(zero, zero, s)
        kto.AddPathAccelerationConstraint(zero, zero, s)
    basis = BsplineBasis(4, n, KnotVectorType.kClampedUniform, 0.0, problem.trajectory.initial_time)
    straight = np.linspace(problem.start_rad, problem.end_rad, n)
    kto.SetInitialGuess(BsplineTrajectory(basis, [c.reshape(3, 1) for c in straight]))
    prog = kto.get_mutable_prog()
    if torque_points is not None:
        add_torque_constraint(problem, kto, prog, torque_points)
    return kto, prog


def torque_function(
    problem: Problem, n: int, u: np.ndarray
) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """``x = [vec(P) (column-major, (3 n,)), Tt] ->``
    ``(vec(tau) (3 N,), d vec(tau) / dx (3 N, 3 n + 1))`` at the points ``u`` (N,): one CasADi
    function of a node (tau and its Jacobian in alpha, alpha', alpha''; our compiled node
    library where there is one, as ours uses), mapped over the points, chained to P and Tt
    through the constant basis in numpy.
    """
    import casadi as ca

    compiled = compiled_node_function(MODEL)  # y = (power, tau, s, reach), with its Jacobian
    if compiled is not None:
        q = [ca.MX.sym(k, 3) for k in ("alpha", "dalpha", "ddalpha")]
        tau = compiled(*q, ca.DM(problem.model_parameters))[3:6]
    else:
        q = [ca.SX.sym(k, 3) for k in ("alpha", "dalpha", "ddalpha")]
        tau = actuator_torques(problem, *q, MODEL)
    node = ca.Function("node", q, [tau, ca.jacobian(tau, ca.vertcat(*q))]).map(len(u))
    sp = ClampedBSpline(n, 3)
    B = [sp.basis_matrix(u, k) for k in range(3)]  # (N, n) each

    def fun(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        P, Tt = np.reshape(x[: 3 * n], (3, n), order="F"), float(x[3 * n])
        states = [P @ B[k].T / Tt**k for k in range(3)]  # (3, N) each
        tau_v, jac = node(*states)
        tau_v = np.asarray(tau_v)  # (3, N)
        J = np.asarray(jac).reshape(3, len(u), 9).transpose(1, 0, 2)  # (N, 3, 9): d tau_k / d q_k
        Ja, Jd, Jdd = J[:, :, 0:3], J[:, :, 3:6], J[:, :, 6:9]
        # d tau_ki / d P_mj (P_mj: leg m of control point j, at x[3 j + m])
        dP = (
            np.einsum("kim,kj->kijm", Ja, B[0])
            + np.einsum("kim,kj->kijm", Jd, B[1]) / Tt
            + np.einsum("kim,kj->kijm", Jdd, B[2]) / Tt**2
        ).reshape(3 * len(u), 3 * n)
        dT = (
            -(
                np.einsum("kim,mk->ki", Jd, states[1])
                + 2.0 * np.einsum("kim,mk->ki", Jdd, states[2])
            )
            / Tt
        )
        return tau_v.ravel(order="F"), np.hstack([dP, dT.reshape(-1, 1)])

    return fun


def add_torque_constraint(problem: Problem, kto: Any, prog: Any, u: np.ndarray) -> None:
    """|tau_i(u_k)| within the problem's torque limits: one generic constraint on all control
    points and the duration (the torques of the closed chain are a nonlinear function of
    alpha, alpha', alpha'' = r(u), r'(u)/T, r''(u)/T^2), its Jacobian by CasADi.
    """
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    n = problem.trajectory.control_points
    fun = torque_function(problem, n, u)

    def tau(z: np.ndarray) -> np.ndarray:
        if z.dtype == float:
            return fun(z)[0]
        y, J = fun(ExtractValue(z).ravel())
        return InitializeAutoDiff(y, J @ ExtractGradient(z)).ravel()

    tl = problem.torque_limits
    N = len(u)
    lo, hi = np.tile(tl[:, 0], N), np.tile(tl[:, 1], N)  # vec(tau): leg fastest
    variables = np.concatenate(
        [np.asarray(kto.control_points()).flatten(order="F"), [kto.duration()]]
    )
    prog.AddConstraint(tau, lo, hi, variables, description="torque limits (complete model)")


def _solver(name: str) -> Any:
    from pydrake.solvers import IpoptSolver, SnoptSolver

    s = SnoptSolver() if name == "SNOPT" else IpoptSolver()
    if not s.available() or not s.enabled():
        raise RuntimeError(f"pydrake's {name} is not available here")
    return s


def drake_iterations(name: str, prog: Any) -> str:
    """Iterations of one (untimed) solve, read from the solver's print file: SNOPT's major
    iterations (minor in brackets), IPOPT's iterations.
    """
    from pydrake.solvers import CommonSolverOption, SolverOptions

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "solver.out"
        opts = SolverOptions()
        opts.SetOption(CommonSolverOption.kPrintFileName, str(path))
        _solver(name).Solve(prog, None, opts)
        text = path.read_text() if path.exists() else ""
    if name == "SNOPT":
        major = re.search(r"No\. of major iterations\s+(\d+)", text)
        minor = re.search(r"No\. of iterations\s+(\d+)", text)
        return f"{major.group(1)} ({minor.group(1)})" if major and minor else "?"
    m = re.search(r"Number of Iterations\.*:\s*(\d+)", text)
    return m.group(1) if m else "?"


def drake_run(
    problem: Problem, name: str, runs: int, torque_points: np.ndarray | None = None
) -> DrakeRun:
    """Build the program and solve it, each ``runs`` times (timed; one untimed call first)."""
    build, (kto, prog) = timed(lambda: drake_program(problem, torque_points), runs)
    solver = _solver(name)
    timing, res = timed(lambda: solver.Solve(prog, None, None), runs)
    traj = kto.ReconstructTrajectory(res)
    cp = np.hstack(traj.control_points())
    T = float(traj.end_time())
    # Drake's basis is ours: its control points through our evaluate() give its trajectory
    t_grid = grid(T)
    ours = evaluate(ClampedBSpline(cp.shape[1], 3), cp, T, t_grid)
    diff = max(
        float(np.abs(a - b).max()) for a, b in zip(ours[:3], drake_samples(traj, t_grid)[:3])
    )
    return DrakeRun(
        name,
        T,
        cp,
        traj,
        bool(res.is_success()),
        res.get_solution_result().name,
        build,
        timing,
        drake_iterations(name, prog),
        check_drake(problem, traj, torque=torque_points is not None),
        diff,
        drake_sizes(prog),
    )


# ----------------------------------------------------------------------------- ours
@dataclass
class OursRun:
    """Our solve() (linear programs for this problem, planning/time_optimal.py) and, for
    comparison, our IPOPT route: solve(..., transcription="kinematic") and a built Planner's
    solve() of the same NLP.
    """

    travel_time: float
    status: str
    solver: str  # "lp", or "ipopt" where the LPs' plan broke a dynamic limit
    iterations: int  # LPs solved (lp), IPOPT iterations (ipopt)
    lower_bound: float  # the LPs' proven lower bound on Tt [s] (nan for ipopt)
    solve: Timing  # solve(): everything the call does
    timings: dict[str, float]  # the last solve()'s own clock: lp / build / ipopt / verification
    check: Check
    ipopt: IpoptRun


@dataclass
class IpoptRun:
    """Our IPOPT route on the same problem."""

    travel_time: float
    status: str
    iterations: int
    passes: int
    solve: Timing  # solve(transcription="kinematic"): build + IPOPT passes + verification
    planner_build: Timing  # Planner(problem, model, transcription="auto")
    planner_solve: Timing  # its solve()
    timings: dict[str, float]
    sizes: dict[str, int]  # what IPOPT sees: free variables, rows per group
    pass_log: str  # iterations of each IPOPT pass (what the check found after it)
    check: Check


def _iterations(sol: Any) -> int:
    return int(getattr(sol.solver, "iterations", getattr(sol.solver, "lps", 0)))


def ipopt_run(problem: Problem, runs: int) -> IpoptRun:
    timing, sol = timed(
        lambda: solve(problem, MODEL, start="initial", transcription="kinematic"), runs
    )
    build, planner = timed(lambda: Planner(problem, MODEL, transcription="auto"), runs)
    p_timing, p_sol = timed(planner.solve, runs)
    if (
        sol.ok
        and p_sol.ok
        and not np.isclose(p_sol.travel_time, sol.travel_time, rtol=1e-9, atol=0.0)
    ):
        raise RuntimeError(
            f"Planner.solve() reached Tt = {p_sol.travel_time}, solve() {sol.travel_time}"
        )
    return IpoptRun(
        float(sol.travel_time),
        str(sol.status.value),
        _iterations(sol),
        len(sol.solver.passes),
        timing,
        build,
        p_timing,
        dict(sol.solver.timings),
        ours_sizes(planner, problem),
        " + ".join(
            f"{q.iterations}" + (f" ({', '.join(q.violated)})" if q.violated else "")
            for q in sol.solver.passes
        ),
        check_ours(problem, np.asarray(sol.control_points), float(sol.travel_time)),
    )


def ours_run(problem: Problem, runs: int, torque: bool = False) -> OursRun:
    timing, sol = timed(lambda: solve(problem, MODEL, start="initial"), runs)
    return OursRun(
        float(sol.travel_time),
        str(sol.status.value),
        sol.solver.name,
        _iterations(sol),
        float(getattr(sol.solver, "lower_bound_s", float("nan"))),
        timing,
        dict(sol.solver.timings),
        check_ours(problem, np.asarray(sol.control_points), float(sol.travel_time), torque),
        ipopt_run(problem, runs),
    )


def ours_sizes(planner: Planner, problem: Problem) -> dict[str, int]:
    """The size of the NLP that IPOPT sees (as Planner._run poses it): free variables (the
    pinned ones are fixed, and IPOPT removes them) and the rows of g with a finite bound, per group.
    """
    nlp = planner.nlp
    _, lbx, ubx, lbg, ubg, _ = nlp.with_problem(problem)
    pins = LiftPins.of(problem)
    pins.apply(nlp.blocks, nlp.groups, lbx, ubx, lbg, ubg)
    rows = finite_rows(lbg, ubg) & ~pins.freed_rows(nlp.groups)
    out = {"variables": int(np.sum(lbx < ubx)), "rows": int(rows.sum())}
    for name, (start, shape) in nlp.groups.entries.items():
        out[name] = int(rows[start : start + int(np.prod(shape))].sum())
    return out


def drake_sizes(prog: Any) -> dict[str, int]:
    """Variables, variable bounds and constraint rows (linear, generic) of a Drake program."""

    def rows(bindings: Any) -> int:
        return sum(b.evaluator().num_constraints() for b in bindings)

    return {
        "variables": prog.num_vars(),
        "bounds": rows(prog.bounding_box_constraints()),
        "linear": rows(prog.linear_constraints()) + rows(prog.linear_equality_constraints()),
        "generic": rows(prog.generic_constraints()),
    }


def constraint_points(problem: Problem) -> np.ndarray:
    """The u of ours' path-constraint points (the Gauss nodes of every span and the knots)."""
    return np.asarray(Planner(problem, MODEL, transcription="auto").nlp.points, dtype=float)


def warm_up() -> None:
    """Build (or load) the compiled node library before anything is timed."""
    if compiled_node_function(MODEL, wait=True) is None:
        print("warning: no compiled node library (no C compiler?): ours runs interpreted")


# ----------------------------------------------------------------------------- tables
@dataclass
class Case:
    """Everything measured at one n on the kinematic problem."""

    n: int
    ours: OursRun
    snopt: DrakeRun
    ipopt: DrakeRun


def kinematic_case(n: int, runs: int) -> Case:
    p = kinematic_problem(n)
    return Case(n, ours_run(p, runs), drake_run(p, "SNOPT", runs), drake_run(p, "IPOPT", runs))


def _status(o: OursRun) -> str:
    return "" if o.status == "optimal" else f" ({o.status})"


def _route(o: OursRun) -> str:
    return f"{o.iterations} LPs" if o.solver == "lp" else f"{o.iterations} (IPOPT, after the LPs)"


def kinematic_tables(cases: list[Case], runs: int) -> list[str]:
    head = [
        "| n | planner | Tt [s] | Tt / Drake+SNOPT | solve [s], median of "
        f"{runs} (min-max) | iterations | excess v [rad/s] | a [rad/s^2] | j [rad/s^3] | angle "
        "[rad] | ends | within 1e-6 rel. | stroke excess [m] (machine, not posed to Drake) |",
        "| --: | :-- | --: | --: | --: | --: | --: | --: | --: | --: | --: | :-- | --: |",
    ]
    rows = []
    for c in cases:
        ref, o, ip = c.snopt.travel_time, c.ours, c.ours.ipopt
        rows.append(
            f"| {c.n} | ours, solve(): linear programs{_status(o)} | {o.travel_time:.5f} | "
            f"{o.travel_time / ref:.4f} | {o.solve.cell()} | {_route(o)} | "
            + " | ".join(o.check.cells())
            + " |"
        )
        rows.append(
            f"| {c.n} | ours, IPOPT: solve(transcription='kinematic') | {ip.travel_time:.5f} | "
            f"{ip.travel_time / ref:.4f} | {ip.solve.cell()} | {ip.iterations} ({ip.passes} "
            "passes) | " + " | ".join(ip.check.cells()) + " |"
        )
        rows.append(
            f"| {c.n} | ours, IPOPT: Planner.solve() (Planner() built in "
            f"{ip.planner_build.median:.3f} s) | {ip.travel_time:.5f} | {ip.travel_time / ref:.4f} "
            f"| {ip.planner_solve.cell()} | {ip.iterations} | (the same plan) | | | | | | |"
        )
        for d in (c.snopt, c.ipopt):
            label = f"Drake + {d.solver}" + ("" if d.success else f" ({d.result})")
            rows.append(
                f"| {c.n} | {label} (program built in {d.build.median:.3f} s) | "
                f"{d.travel_time:.5f} | {d.travel_time / ref:.4f} | {d.solve.cell()} | "
                f"{d.iterations} | " + " | ".join(d.check.cells()) + " |"
            )
    return head + rows


def ratio_table(cases: list[Case]) -> tuple[list[str], list[str]]:
    """The ratios per n, and a sentence for each n where ours is slower (or longer)."""
    rows = [
        "| n | ours solve() / Drake+SNOPT (build + solve) | Tt ours - Tt Drake+SNOPT [ms] | "
        "target met (time and Tt) | ours IPOPT solve() / Drake+SNOPT | ours IPOPT "
        "Planner.solve() / SNOPT solve | ours solve() / Drake+IPOPT (build + solve) |",
        "| --: | --: | --: | :-- | --: | --: | --: |",
    ]
    verdicts = []
    for c in cases:
        o, s, i = c.ours, c.snopt, c.ipopt
        drake_s = s.build.median + s.solve.median
        r_solve = o.solve.median / drake_s
        r_ip, r_planner = (
            o.ipopt.solve.median / drake_s,
            o.ipopt.planner_solve.median / s.solve.median,
        )
        r_ipopt = o.solve.median / (i.build.median + i.solve.median)
        dT = 1e3 * (o.travel_time - s.travel_time)
        met = r_solve <= 1.0 and dT <= 0.0
        rows.append(
            f"| {c.n} | {r_solve:.2f}x | {dT:+.3f} | {'yes' if met else '**no**'} | {r_ip:.1f}x | "
            f"{r_planner:.1f}x | {r_ipopt:.2f}x |"
        )
        if not met:
            verdicts.append(
                f"n = {c.n}: ours (solve()) takes {o.solve.median:.4f} s against Drake + SNOPT's "
                f"{drake_s:.4f} s (build + solve), {r_solve:.2f}x as long, "
                f"{100 * (r_solve - 1):.0f} % over the target; its Tt is {abs(dT):.3f} ms "
                f"{'shorter' if dT < 0 else 'longer'} than Drake + SNOPT's."
            )
    return rows, verdicts


def time_split_table(cases: list[Case]) -> list[str]:
    rows = [
        "| n | solve() [s] | linear programs [s] | LPs | ms / LP | 1 kHz verification [s] | the "
        "rest [s] | IPOPT route: solve() [s] | build [s] | IPOPT [s] | verification [s] | "
        "iterations (passes) | IPOPT ms / iteration | Drake+SNOPT ms / major iteration | "
        "IPOPT iterations per pass (left between the nodes) |",
        "|" + " --: |" * 14 + " :-- |",
    ]
    for c in cases:
        tm, total, ip = c.ours.timings, c.ours.solve.times[-1], c.ours.ipopt
        lp, ver = tm.get("lp", 0.0), tm.get("verification", 0.0)
        b, it, iv = (ip.timings.get(k, 0.0) for k in ("build", "ipopt", "verification"))
        major = c.snopt.iterations.split()[0]
        per_major = (
            f"{1e3 * c.snopt.solve.median / int(major):.1f}"
            if major.isdigit() and int(major)
            else "-"
        )
        rows.append(
            f"| {c.n} | {total:.4f} | {lp:.4f} | {c.ours.iterations} | "
            f"{1e3 * lp / max(c.ours.iterations, 1):.2f} | {ver:.4f} | {total - lp - ver:.4f} | "
            f"{ip.solve.times[-1]:.3f} | {b:.3f} | {it:.3f} | {iv:.3f} | {ip.iterations} "
            f"({ip.passes}) | {1e3 * it / max(ip.iterations, 1):.1f} | {per_major} | "
            f"{ip.pass_log} |"
        )
    return rows


def size_table(cases: list[Case]) -> list[str]:
    """The two NLPs' sizes: ours as IPOPT sees it, Drake's as SNOPT does."""
    rows = [
        "| n | ours (IPOPT's NLP): free variables | rows | of which power split (equalities) | "
        "stroke + reach | "
        "velocity + acceleration (at the nodes and knots) | jerk limit | Drake: variables | "
        "variable bounds | linear rows | nonlinear rows (acceleration, jerk) |",
        "| --: | --: | --: | --: | --: | --: | --: | --: | --: | --: | --: |",
    ]
    for c in cases:
        o, d = c.ours.ipopt.sizes, c.snopt.sizes
        rows.append(
            f"| {c.n} | {o['variables']} | {o['rows']} | {o.get('power', 0)} | "
            f"{o.get('stroke', 0) + o.get('reach', 0)} | "
            f"{o.get('velocity', 0) + o.get('acceleration', 0)} | {o.get('jerk_limit', 0)} | "
            f"{d['variables']} | {d['bounds']} | {d['linear']} | {d['generic']} |"
        )
    return rows


def where_the_time_goes(cases: list[Case]) -> str:
    """The conclusion drawn from the tables above, with their numbers."""
    share = {
        k: [c.ours.timings.get(k, 0.0) / c.ours.solve.times[-1] for c in cases]
        for k in ("lp", "verification")
    }
    per_lp = [1e3 * c.ours.timings.get("lp", 0.0) / max(c.ours.iterations, 1) for c in cases]
    gap = [c.ours.travel_time / c.ours.lower_bound - 1.0 for c in cases]
    vs_ip = [c.ours.ipopt.solve.median / c.ours.solve.median for c in cases]
    longer = [1e3 * (c.snopt.travel_time - c.ours.travel_time) for c in cases]
    shorter_ip = [1e3 * (c.ours.ipopt.travel_time - c.ours.travel_time) for c in cases]
    return (
        "**Where ours' time goes.** solve() plans this problem by linear programs "
        "(planning/time_optimal.py): each leg's minimum time by steps from below on the LPs' "
        "duals, velocity cuts at the span vertices, every LP re-solved by HiGHS from the last "
        f"basis: {min(c.ours.iterations for c in cases)}-{max(c.ours.iterations for c in cases)} "
        f"LPs at {min(per_lp):.2f}-{max(per_lp):.2f} ms each (Python included), "
        f"{100 * min(share['lp']):.0f}-{100 * max(share['lp']):.0f} % of the call; the 1 kHz "
        "verification on the complete model (compiled torques) "
        f"{100 * min(share['verification']):.0f}-{100 * max(share['verification']):.0f} %; the "
        "rest is E of the initial trajectory and of the plan by the node quadrature and the "
        "Solution. Its Tt is within "
        f"{max(gap):.1e} of the LPs' proven lower bound, {min(longer):.3f}-{max(longer):.3f} ms "
        "shorter than Drake + SNOPT's (whose convex-hull bounds are conservative) and "
        f"{min(shorter_ip):.3f}-{max(shorter_ip):.3f} ms shorter than our IPOPT route's "
        f"(tightened node bounds), which takes {min(vs_ip):.0f}-{max(vs_ip):.0f}x as long."
    )


TORQUE_KINDS = ("velocity", "acceleration", "jerk", "angle", "torque")


def _torque_cells(ck: Check) -> str:
    kin = " / ".join(_num(ck.excess[k]) for k in TORQUE_KINDS[:4])
    return (
        f"{ck.torque_peak:.4f} | {_num(ck.excess['torque'])} | {kin} | {ck.ends:.0e} | "
        f"{'yes' if ck.ok else '**no**'} |"
    )


def torque_tables(
    cases: list[Case], runs: int, sizes: tuple[int, ...]
) -> tuple[list[str], list[str]]:
    """Rows of the torque-limited runs, and sentences on ours against Drake + SNOPT's try."""
    rows = [
        f"| n | abs(tau_i) <= [N m] | planner | Tt [s] | solve [s], median of {runs} (min-max) | "
        "iterations | max abs(tau) [N m] | torque excess [N m] | excess v / a / j / angle | ends | "
        "within 1e-6 rel. |",
        "| --: | --: | :-- | --: | --: | --: | --: | --: | --: | --: | :-- |",
    ]
    notes = []
    for n in sizes:
        case = next((c for c in cases if c.n == n), None)
        for limit in (None, BINDING_TORQUE):
            p = kinematic_problem(n, torque=True)
            if limit is not None:
                p = p.replace({"limits.torque": [-limit, limit]})
            shown = f"{p.torque_limits[0, 1]:g}" + (" (min_time.yaml)" if limit is None else "")
            o = ours_run(p, runs, torque=True)
            rows.append(
                f"| {n} | {shown} | ours, solve(){_status(o)} | {o.travel_time:.5f} | "
                f"{o.solve.cell()} | {_route(o)} | " + _torque_cells(o.check)
            )
            if case is not None:
                for d in (case.snopt, case.ipopt):
                    rows.append(
                        f"| {n} | {shown} | Drake + {d.solver}'s kinematic plan (above), checked | "
                        f"{d.travel_time:.5f} | - | - | "
                        + _torque_cells(check_drake(p, d.trajectory, True))
                    )
            if limit is None:
                continue
            u = constraint_points(p)
            d = drake_run(p, "SNOPT", runs, torque_points=u)
            rows.append(
                f"| {n} | {shown} | Drake + SNOPT + generic torque constraint at ours' {len(u)} "
                "points"
                + ("" if d.success else f" ({d.result})")
                + f" | {d.travel_time:.5f} | {d.solve.cell()} | "
                f"{d.iterations} | " + _torque_cells(d.check)
            )
            notes.append(
                f"n = {n}, abs(tau_i) <= {limit:g} N m: ours {o.solve.median:.3f} s, Tt "
                f"{o.travel_time:.5f} s ({'passes' if o.check.ok else 'fails'} the grid check); "
                f"Drake + SNOPT with the torque constraint {d.build.median + d.solve.median:.3f} s "
                f"(build + solve), Tt {d.travel_time:.5f} s "
                f"({'passes' if d.check.ok else 'fails'}, torque excess "
                f"{_num(d.check.excess['torque'])} N m between its points): ours takes "
                f"{o.solve.median / (d.build.median + d.solve.median):.1f}x as long."
            )
    return rows, notes


def profile_ours(n: int = 20, top: int = 10) -> str:
    """A cProfile of one of our solve() calls (after an untimed one), the ``top`` entries by
    own time.
    """
    import io

    p = kinematic_problem(n)
    solve(p, MODEL, start="initial")
    prof = cProfile.Profile()
    prof.enable()
    solve(p, MODEL, start="initial")
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


def machine() -> str:
    import platform

    return f"{platform.machine()}, CPython {platform.python_version()}, {os.cpu_count()} cores"


def section(runs: int, sizes: tuple[int, ...]) -> str:
    """Measure everything and return the Markdown section."""
    from importlib.metadata import version

    warm_up()
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    cases = [kinematic_case(n, runs) for n in sizes]
    load_mid = os.getloadavg()
    ratios, verdicts = ratio_table(cases)
    torque, notes = torque_tables(cases, runs, sizes)
    load1 = os.getloadavg()
    wall = time.perf_counter() - t0
    basis = max(d.basis_diff for case in cases for d in (case.snopt, case.ipopt))
    quiet = (
        "a quiet machine"
        if max(load0[0], load_mid[0], load1[0]) < 2.0
        else "other processes were running: the times of both sides are inflated by the load"
    )
    return "\n".join(
        [
            "## Minimum time against Drake's KinematicTrajectoryOptimization",
            "",
            f"Produced by `python benchmarks/bench_drake.py --runs {runs}` on {machine()}, drake "
            f"{version('drake')}, in-process, {wall:.0f} s in all. Machine load (os.getloadavg, "
            f"1/5/15 min) at the start: {', '.join(f'{a:.2f}' for a in load0)}; after the "
            f"kinematic part: {load_mid[0]:.2f}; at the end: {load1[0]:.2f} ({quiet}).",
            "",
            "The kinematic minimum-time problem of problems/min_time.yaml with its torque limits "
            "removed: cubic clamped uniform B-spline with n control points, v = a = 0 at both "
            "ends, |v| <= 1.5 rad/s, |a| <= 25 rad/s^2, |j| <= 600 rad/s^3 per leg, the "
            "crank-angle box, Tt in [0.05, 0.5] s, the same start and end angles. Drake: "
            "`KinematicTrajectoryOptimization(3, n, spline_order=4)`, `AddDurationCost(1)`, "
            "`AddPositionBounds`, `AddVelocityBounds`, `AddAccelerationBounds`, `AddJerkBounds` "
            "(all on the derivative control points: convex hull, conservative), "
            "`AddDurationConstraint`, `AddPathPositionConstraint` / `AddPathVelocityConstraint` / "
            "`AddPathAccelerationConstraint` at s = 0 and 1, the straight line of T0 = 0.3 s as "
            "initial guess; `SnoptSolver` and `IpoptSolver` at Drake's default options. Drake's "
            "solve time is `Solve(prog)` alone, the program's build time beside it; its iterations "
            "(SNOPT: major, minor in brackets) come from an extra untimed solve with a print file. "
            "Ours: `solve(problem, 'complete', start='initial')`, all that the call does: with "
            "weights (0, 1, 0) and kinematic limits it plans by linear programs "
            "(planning/time_optimal.py: HiGHS through highspy), then verifies the plan on the "
            "complete model's 1 kHz grid (torques, strokes, reach included; the NLP would "
            "take over where one of them broke) and reports E by the node quadrature. Beside it, "
            "our IPOPT route: `solve(..., transcription='kinematic')` (build, IPOPT, the "
            "verification and the tightening passes it triggers) and a built `Planner(problem, "
            "'complete', transcription='auto')`'s `solve()` (its IPOPT passes and verification, "
            "no build). The compiled node library is built before anything is timed (warm "
            "cache), and every timed series follows one untimed call, for both sides "
            "(imports and first calls are not timed).",
            "",
            f"Every plan is checked by the same function on a {CHECK_RATE / 1e3:.0f} kHz grid: "
            "Drake's `BsplineTrajectory` and its `MakeDerivative(1..3)`, ours through "
            "`model.bspline.evaluate`; the largest excess over each limit and whether every one is "
            "within max(1e-6 |bound|, 1e-9), planning/verify.py's tolerance (ends: the largest "
            "error of the start/end angles and of v, a there, within 1e-9). Drake's basis is ours: "
            f"its control points through our evaluate() reproduce its trajectory to {basis:.0e}.",
            "",
            *kinematic_tables(cases, runs),
            "",
            *ratios,
            "",
            "**Where ours is slower:** "
            + (
                " ".join(verdicts)
                if verdicts
                else "nowhere: ours is at or below Drake + SNOPT at every n, with a Tt no longer."
            ),
            "",
            "The time of our last timed solve() by its own clock (and of the IPOPT route's), and "
            "the sizes of IPOPT's and Drake's NLPs:",
            "",
            *time_split_table(cases),
            "",
            *size_table(cases),
            "",
            where_the_time_goes(cases),
            "",
            "### Torque limits",
            "",
            "Ours with the torque limits of min_time.yaml (|tau_i| <= 5 N m; they do not bind: the "
            f"kinematic plans peak below 1 N m) and with |tau_i| <= {BINDING_TORQUE:g} N m, which "
            "binds (added here so that the torque constraint changes the answer).",
            "",
            "Drake's KinematicTrajectoryOptimization cannot pose the torque limits of this "
            "machine. It constrains the path r(s) and its derivatives in configuration space only "
            "(bounds on the control points and the derivative control points, scaled by the "
            "duration). Its one dynamic constraint, `AddEffortBoundsAtNormalizedTimes(plant, s)`, "
            "needs a `MultibodyPlant` whose positions are the 3 decision variables with v = q' and "
            "applies the plant's tree inverse dynamics M(q) v' + C(q, v) v - tau_g(q) = B u: the "
            "CaPaMan's closed chains make a plant with more positions than its 3 cranks plus loop "
            "constraints, whose constraint forces that inverse dynamics leaves out. Our crank "
            "torques of the complete model are a nonlinear function tau(alpha, alpha', alpha'') "
            "(the closed-chain kinematics solved inside), so they need a custom constraint per "
            "sample. Tried: one generic `prog.AddConstraint` over all control points and the "
            "duration, tau at ours' constraint points (the Gauss nodes and knots) with alpha = "
            "r(u), alpha' = r'(u) / T, alpha'' = r''(u) / T^2, evaluated with its Jacobian by a "
            "CasADi function of our model through a Python callback (about 40 lines), solved by "
            "SNOPT from the same straight line. It holds the torques at those points only; ours "
            "also checks the 1 kHz grid and tightens the bounds where a torque leaves its limit "
            "between them.",
            "",
            *torque,
            "",
            *notes,
            "",
        ]
    )


BINDING_TORQUE = 0.7  # N m: below the kinematic plans' peak (about 0.85 N m), so it binds


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument(
        "--runs",
        type=int,
        default=3,
        help="runs per measurement, median reported (default: %(default)s)",
    )
    ap.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=list(SIZES),
        help="control points (default: 12 20 30)",
    )
    ap.add_argument(
        "--no-publish", action="store_true", help="print only; do not write results/benchmarks.md"
    )
    ap.add_argument(
        "--profile", action="store_true", help="also print a cProfile of one of our solves (n = 20)"
    )
    args = ap.parse_args()
    text = section(max(args.runs, 1), tuple(args.sizes))
    if args.no_publish:
        print(text)
    else:
        publish("drake", text)
    if args.profile:
        print(profile_ours())


if __name__ == "__main__":
    main()
