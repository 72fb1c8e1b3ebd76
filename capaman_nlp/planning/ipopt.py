"""Solving a built NLP with IPOPT and verifying the result.

:class:`Planner` owns one built NLP and one IPOPT instance: ``Planner.solve(problem)``
re-solves for any problem of the same structure (weights, limits, masses, lengths,
start/end change only numbers), which is what sweeps and sensitivity studies use.

Path constraints (torque, stroke, reachability) are imposed at the quadrature nodes and
the knots; after a solve the trajectory is checked on a 1 kHz grid. Where it leaves a
limit between those points, the bounds of that leg are tightened by the excess (plus a
margin) and IPOPT is warm-started again, up to ``refine`` times: the bounds change, never
the graph. A limited-memory solve that fails (not: is infeasible) is repeated with the
exact Hessian.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import ProblemError, SolverError
from ..model.kinematics import platform_pose
from ..problem import Problem
from ..records import ActiveConstraint, IpoptInfo, IpoptPass, KKTPoint, Solution, SolverInfo, Status, Verification
from ..transcription import NLP, build_nlp, parameter_values
from .active import active_constraints
from .verify import UNIT_SUFFIX, verify

SUCCESS = {"Solve_Succeeded": Status.OPTIMAL, "Solved_To_Acceptable_Level": Status.ACCEPTABLE}
#: IPOPT's own certificate: it converged to a (local) minimiser of the infeasibility. Every
#: other unsuccessful status (Restoration_Failed, Error_In_Step_Computation, iteration or
#: time limits, ...) is a breakdown of the solver, not a proof, and is reported "failed".
INFEASIBLE = {"Infeasible_Problem_Detected"}
START_MARGIN = 0.01   # power split of IPOPT's start, inside its bounds (see NLP.pack)


@dataclass
class IpoptRun:
    """What one :meth:`Planner._run` produced: the final IPOPT result and its verification."""

    nlp: NLP
    result: dict[str, Any]        # CasADi's solver output (x, f, g, lam_x, lam_g, ...)
    x: np.ndarray
    p: np.ndarray
    control_points: np.ndarray    # (3, n) rad
    travel_time: Any              # s, or the segment times (S,) [s] of a task
    verification: Verification
    return_status: str
    status: Status
    passes: list[IpoptPass]
    iterations: int
    bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]   # (lbx, ubx, lbg, ubg) of the last pass


class Planner:
    """One built NLP plus its IPOPT solver, reusable across problems of one structure.

    Args:
        problem: the problem to build for; model: ``"simplified"`` or ``"complete"``;
        hessian: ``"limited-memory"`` (default: fastest here) or ``"exact"``;
        nodes_per_span: Gauss-Legendre nodes per knot span (default: the problem's);
        ipopt: extra IPOPT options, e.g. ``{"max_iter": 200}``;
        fallback: when a limited-memory solve fails (not: is infeasible), solve again
            with the exact Hessian (built on first need). Flat problems, such as
            energy-only objectives whose optimum is nearly degenerate, need it.
    """

    def __init__(self, problem: Problem, model: str = "complete", *,
                 hessian: str = "limited-memory", nodes_per_span: int | None = None,
                 ipopt: dict[str, Any] | None = None, fallback: bool = True) -> None:
        t0 = time.perf_counter()
        self._args: tuple[str, int | None, dict[str, Any]] = (model, nodes_per_span, dict(ipopt or {}))
        self.nlp: NLP = build_nlp(problem, model, nodes_per_span=nodes_per_span, hessian=hessian)
        self.solver = self._ipopt(self.nlp)
        self.fallback = fallback and hessian == "limited-memory"
        self._exact: tuple[NLP, Any] | None = None
        self.clock: dict[str, float] = {"ipopt": 0.0, "verification": 0.0}
        self.build_time = time.perf_counter() - t0

    def _ipopt(self, nlp: NLP) -> Any:
        opts: dict[str, Any] = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                                "ipopt.tol": 1e-8,
                                # limited memory: converges in <= 60 iterations or needs the
                                # exact Hessian (see fallback); exact: a generous cap
                                "ipopt.max_iter": 150 if nlp.hessian == "limited-memory" else 500,
                                # IPOPT relaxes bounds by 1e-8 internally; hand back x inside them
                                "ipopt.honor_original_bounds": "yes"}
        if nlp.hessian == "limited-memory":
            opts["ipopt.hessian_approximation"] = "limited-memory"
        for k, v in self._args[2].items():
            opts[f"ipopt.{k}"] = v
        try:
            return ca.nlpsol("capaman", "ipopt", nlp.nlp_dict(), opts)
        except RuntimeError as exc:
            raise SolverError("build_failed", str(exc).splitlines()[-1]) from None

    def _exact_solver(self) -> tuple[NLP, Any]:
        if self._exact is None:
            model, nps, _ = self._args
            nlp = build_nlp(self.nlp.problem, model, nodes_per_span=nps, hessian="exact")
            self._exact = (nlp, self._ipopt(nlp))
        return self._exact

    @property
    def problem(self) -> Problem:
        """The problem the NLP was built for."""
        return self.nlp.problem

    def solve(self, problem: Problem | None = None, *, guess: tuple[np.ndarray, float] | None = None,
              refine: int = 3, jerk_max: float | None = None) -> Solution:
        """Solve for ``problem`` (default: the one built for), from ``guess`` = (control
        points (3, n) [rad], Tt [s]) or the problem's initial trajectory.

        ``jerk_max`` [rad/s^3] bounds J (the epsilon-constraint studies): it is an upper
        bound on the jerk epigraph variable, so it too changes no graph.
        """
        problem = self.nlp.problem if problem is None else problem
        t_start = time.perf_counter()
        self.clock = {"ipopt": 0.0, "verification": 0.0}
        run = self._run(self.nlp, self.solver, problem, guess, refine, jerk_max)
        fallback = None
        if self.fallback and run.status == Status.FAILED:
            fallback = run.return_status
            nlp, solver = self._exact_solver()
            run = self._run(nlp, solver, problem, guess, refine, jerk_max, run.passes, run.iterations)
        nlp, r = run.nlp, run.result
        info = IpoptInfo(name="ipopt", return_status=run.return_status, build_time_s=self.build_time,
                         solve_time_s=time.perf_counter() - t_start, success=run.return_status in SUCCESS,
                         iterations=run.iterations, passes=run.passes, hessian=nlp.hessian,
                         fallback_from=fallback, nodes_per_span=len(nlp.nodes) // nlp.spline.spans,
                         objective_nlp=float(r["f"]), compiled=nlp.compiled,
                         timings={"build": self.build_time, **self.clock})
        sol = self.solution(problem, run.control_points, run.travel_time, run.status, info, run.verification,
                            active_constraints(nlp, r, run.x, run.bounds, jerk_max))
        sol.kkt = KKTPoint(x=run.x, p=run.p, lam_x=np.array(r["lam_x"]).ravel(),
                           lam_g=np.array(r["lam_g"]).ravel(), f=float(r["f"]), hessian=nlp.hessian)
        return sol

    def _run(self, nlp: NLP, solver: Any, problem: Problem, guess: tuple[np.ndarray, float] | None,
             refine: int, jerk_max: float | None, passes: list[IpoptPass] | None = None,
             iters: int = 0) -> IpoptRun:
        """IPOPT, then the fine-grid check, tightening node bounds and warm-starting again
        while only torque/stroke limits are left between nodes (at most ``refine`` times).
        """
        p, lbx, ubx, lbg, ubg, x0 = nlp.with_problem(problem)
        check_reference(problem, nlp.reference(p))
        if jerk_max is not None:
            ubx[nlp.blocks.slice("J")] = jerk_max / nlp.reference(p)[1]
        cp0, T0 = nlp.initial_plan(problem) if guess is None else (np.asarray(guess[0], dtype=float), guess[1])
        x0 = nlp.pack(cp0, T0, p, margin=START_MARGIN)
        passes = [] if passes is None else list(passes)
        clock = self.clock
        for k in range(refine + 1):
            t0 = time.perf_counter()
            r = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            clock["ipopt"] += time.perf_counter() - t0
            st = solver.stats()
            iters += int(st.get("iter_count", 0))
            x = np.array(r["x"]).ravel()
            cp, Tt = nlp.plan_of(x, p)
            t0 = time.perf_counter()
            ver = verify(problem, nlp.model, cp, Tt, float(nlp.funcs["metrics"](x, p)[1]))
            clock["verification"] += time.perf_counter() - t0
            passes.append(IpoptPass(return_status=st["return_status"], iterations=int(st.get("iter_count", 0)),
                                    hessian=nlp.hessian, violated=list(ver.violated)))
            fixable = set(ver.violated) <= {"torque", "stroke", "velocity", "acceleration", *UNIT_SUFFIX}
            if st["return_status"] not in SUCCESS or ver.ok or not fixable or k == refine:
                break
            _tighten(nlp, ver, lbg, ubg)
            x0 = x
        ret = st["return_status"]
        if ret in SUCCESS:
            status = SUCCESS[ret] if ver.ok else Status.LIMIT_VIOLATED
        else:
            proven = ret in INFEASIBLE or ends_infeasible(problem)
            status = Status.INFEASIBLE if proven else Status.FAILED
        return IpoptRun(nlp=nlp, result=r, x=x, p=p, control_points=cp, travel_time=Tt, verification=ver,
                        return_status=ret, status=status, passes=passes, iterations=iters,
                        bounds=(lbx, ubx, lbg, ubg))

    def solution(self, problem: Problem, control_points: np.ndarray, travel_time: Any,
                 status: Status, solver_info: SolverInfo, verification: Verification | None = None,
                 active: list[ActiveConstraint] | None = None) -> Solution:
        """A :class:`~capaman_nlp.records.Solution` for any trajectory of this NLP's
        structure (verified here when ``verification`` is not given).
        """
        nlp = self.nlp
        if verification is None:
            x = nlp.pack(control_points, travel_time, nlp.with_problem(problem)[0])
            e_quad = float(nlp.funcs["metrics"](x, parameter_values(problem, nlp.params))[1])
            verification = verify(problem, nlp.model, control_points, travel_time, e_quad)
        p = parameter_values(problem, nlp.params)
        init = nlp.metrics(*nlp.initial_plan(problem), p)
        opt = nlp.metrics(control_points, travel_time, p)
        seg = np.asarray(travel_time, dtype=float) if nlp.task else None
        total = float(seg.sum()) + problem.dwell_time if seg is not None else float(travel_time)
        return Solution(problem=problem, model=nlp.model, status=status, solver=solver_info, segment_times=seg,
                        control_points=np.asarray(control_points), travel_time=total,
                        knots=nlp.spline.knots.copy(), degree=nlp.spline.degree, initial=init,
                        optimal=opt, verification=verification, active_constraints=active or [])


def ends_infeasible(problem: Problem) -> bool:
    """A proof of infeasibility: a rest pose (fixed in every plan) leaves ``geometry.stroke``."""
    lo, hi = problem.geometry.stroke
    for pose in (problem.start_rad, problem.end_rad):
        _, _, s = platform_pose(problem, pose)
        if np.any(s < lo) or np.any(s > hi):
            return True
    return False


def check_reference(problem: Problem, reference: tuple[float, float]) -> None:
    """E0 and J0 normalise f: they must not vanish. Warn about the signed energy, whose
    integral is the potential-energy change for every rest-to-rest motion.
    """
    E0, J0 = reference
    mode = problem.objective.energy
    if mode == "signed":
        warnings.warn("objective.energy = 'signed' (the paper's eq. 17 as printed) does not depend on the "
                      "trajectory for a rest-to-rest motion: it equals the potential-energy change",
                      SignedEnergyWarning, stacklevel=4)
    if not J0 > 1e-9:                    # rad/s^3; round-off of D3 p on a still trajectory
        if problem.trajectory.start_deg == problem.trajectory.end_deg:
            raise ProblemError("trajectory.end_deg", list(problem.trajectory.end_deg or ()),
                               "equals start_deg: the initial trajectory does not move (J0 = 0)")
        raise ProblemError("trajectory.initial_control_points_deg", None,
                           "the initial trajectory has no jerk (J0 = 0): J/J0 is undefined")
    if problem.objective.weights[0] > 0 and not abs(E0) > 1e-12:
        raise ProblemError("objective.energy", mode, f"E0 of the initial trajectory is {E0:.3g} J: "
                           "E/E0 is undefined (start and end at one height with signed energy?)")


class SignedEnergyWarning(UserWarning):
    """The signed actuator work is trajectory-independent for rest-to-rest motions."""


def _tighten(nlp: NLP, ver: Verification, lbg: np.ndarray, ubg: np.ndarray) -> None:
    """Shrink the node bounds of the legs whose torque, stroke, rate, acceleration or motor
    quantity left its limit between nodes.
    """
    g = nlp.groups
    for group, key, scale in (("torque", "torque_Nm", nlp.scales["torque"]),
                              ("stroke", "stroke_m", nlp.scales["stroke"]),
                              ("velocity", "velocity_rad_s", nlp.scales["velocity"]),
                              ("acceleration", "acceleration_rad_s2", nlp.scales["acceleration"]),
                              *[(k, f"{k}_{u}", nlp.scales[k]) for k, u in UNIT_SUFFIX.items() if k in g.entries]):
        excess = np.asarray(ver.worst[key]) / scale
        sl = g.slice(group)
        N = g.entries[group][1][1]
        for i in range(3):
            if excess[i] > 0:
                d = 1.5 * excess[i] + 1e-6
                rows = slice(sl.start + i * N, sl.start + (i + 1) * N)
                lbg[rows] = np.where(np.isfinite(lbg[rows]), lbg[rows] + d, lbg[rows])
                ubg[rows] = np.where(np.isfinite(ubg[rows]), ubg[rows] - d, ubg[rows])
