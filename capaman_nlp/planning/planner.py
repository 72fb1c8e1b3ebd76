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

IPOPT sees only the rows of g with a finite bound (absent kinematic limits are +-inf rows,
a third of g and ~40 % of an iteration); their multipliers are 0. A re-solve from this
planner's previous solution (a sweep's neighbour, a re-plan) starts IPOPT from its x and
multipliers (:data:`WARM_START`), and cold if that fails; when the two problems pin other
lifted variables (:class:`~capaman_nlp.transcription.lift_pins.LiftPins`), from its plan alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..exceptions import SolverError
from ..problem import Problem
from ..records import (
    ActiveConstraint,
    IpoptInfo,
    IpoptPass,
    KKTPoint,
    Solution,
    SolverInfo,
    Status,
    Verification,
)
from ..transcription import NLP, build_nlp, parameter_values
from ..transcription.kinematic import build_kinematic_nlp, kinematic_eligible
from ..transcription.lift_pins import LiftPins
from .active import active_constraints
from .prechecks import SignedEnergyWarning, check_reference, ends_infeasible
from .tightening import TIGHTENED, tighten

__all__ = [
    "Planner",
    "IpoptRun",
    "SUCCESS",
    "INFEASIBLE",
    "SignedEnergyWarning",
    "check_reference",
    "ends_infeasible",
    "finite_rows",
]
from .verify_scenarios import verify_machines

SUCCESS = {"Solve_Succeeded": Status.OPTIMAL, "Solved_To_Acceptable_Level": Status.ACCEPTABLE}
#: IPOPT's own certificate: it converged to a (local) minimiser of the infeasibility. Every
#: other unsuccessful status (Restoration_Failed, Error_In_Step_Computation, iteration or
#: time limits, ...) is a breakdown of the solver, not a proof, and is reported "failed".
INFEASIBLE = {"Infeasible_Problem_Detected"}
START_MARGIN = 0.01  # power split of IPOPT's start, inside its bounds (see NLP.pack)
#: IPOPT options of a warm re-solve from the previous solution and its multipliers (a
#: warm start that needs more than max_iter iterations is repeated cold). ``mu_init`` only
#: applies with mu_strategy monotone, IPOPT's default for the exact Hessian; with the
#: limited-memory Hessian its default is adaptive, which ignores mu_init
#: (print_user_options: "used: no").
WARM_START = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-4,
    "warm_start_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "max_iter": 30,
}


Start = tuple[np.ndarray, np.ndarray, np.ndarray]  # (x, lam_x, lam_g) of a warm re-solve


#: The checks of the limits a kinematic NLP leaves out (:mod:`capaman_nlp.transcription.kinematic`).
DYNAMIC_CHECKS = {"torque", "stroke", "reach", "current", "voltage", "motor_torque"}


def needs_full(run: IpoptRun) -> bool:
    """A kinematic run whose plan breaks a left-out limit on the fine grid, or that failed:
    the full NLP must solve the problem (a relaxation's infeasibility is the problem's).
    """
    return run.status == Status.FAILED or bool(DYNAMIC_CHECKS & set(run.verification.violated))


def finite_rows(lbg: np.ndarray, ubg: np.ndarray) -> np.ndarray:
    """Boolean mask of the constraint rows with at least one finite bound."""
    return np.isfinite(lbg) | np.isfinite(ubg)


@dataclass
class IpoptRun:
    """What one :meth:`Planner._run` produced: the final IPOPT result and its verification."""

    nlp: NLP
    result: dict[str, Any]  # CasADi's solver output (x, f, g, lam_x, lam_g, ...)
    x: np.ndarray
    p: np.ndarray
    control_points: np.ndarray  # (3, n) rad
    travel_time: Any  # s, or the segment times (S,) [s] of a task
    verification: Verification
    return_status: str
    status: Status
    passes: list[IpoptPass]
    iterations: int
    bounds: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray
    ]  # (lbx, ubx, lbg, ubg) of the last pass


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

    def __init__(
        self,
        problem: Problem,
        model: str = "complete",
        *,
        hessian: str = "limited-memory",
        nodes_per_span: int | None = None,
        ipopt: dict[str, Any] | None = None,
        fallback: bool = True,
        transcription: str = "full",
    ) -> None:
        t0 = time.perf_counter()
        self._args: tuple[str, int | None, dict[str, Any]] = (
            model,
            nodes_per_span,
            dict(ipopt or {}),
        )
        kinematic = transcription == "kinematic" or (
            transcription == "auto" and kinematic_eligible(problem)
        )
        build = build_kinematic_nlp if kinematic else build_nlp
        self.nlp: NLP = build(problem, model, nodes_per_span=nodes_per_span, hessian=hessian)
        self._full: NLP | None = None
        self._rows = finite_rows(self.nlp.lbg, self.nlp.ubg)
        self._solvers: dict[tuple[int, bool, bytes], tuple[NLP, Any]] = {}  # NLP held: unique ids
        self._g: dict[int, ca.Function] = {}
        # the last solution: (NLP, control points, Tt, IPOPT result, its problem's pins)
        self._last: tuple[NLP, np.ndarray, Any, dict[str, Any], LiftPins] | None = None
        self._exact: NLP | None = None
        # the instance the base problem's first solve uses: its rows less those its pins free
        # (an instance over other rows was built here and never used: 0.1 s a Planner)
        freed = LiftPins.of(self.nlp.problem).freed_rows(self.nlp.groups)
        self.solver = self._solver(self.nlp, self._rows & ~freed, warm=False)
        self.fallback = fallback and hessian == "limited-memory"
        self.clock: dict[str, float] = {"ipopt": 0.0, "verification": 0.0}
        self.build_time = time.perf_counter() - t0

    def _solver(self, nlp: NLP, rows: np.ndarray, warm: bool) -> Any:
        """The IPOPT instance of ``nlp`` over the constraint ``rows`` (cold or warm), cached."""
        key = (id(nlp), warm, rows.tobytes())
        if key not in self._solvers:
            self._solvers[key] = (nlp, self._ipopt(nlp, rows, warm))
        return self._solvers[key][1]

    def _ipopt(self, nlp: NLP, rows: np.ndarray, warm: bool = False) -> Any:
        opts: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-8,
            # limited memory: converges or needs the exact Hessian (fallback)
            "ipopt.max_iter": 150 if nlp.hessian == "limited-memory" else 500,
            # IPOPT relaxes bounds by 1e-8 internally; hand back x inside them
            "ipopt.honor_original_bounds": "yes",
        }
        if nlp is self._exact:  # the retry of a flat problem: x* is fixed to ~tol / multiplier
            opts["ipopt.tol"] = 1e-10
        if nlp.hessian == "limited-memory":
            opts["ipopt.hessian_approximation"] = "limited-memory"
            opts["ipopt.mumps_permuting_scaling"] = 0  # MC64: 30 % of a solve here, same iterations
            # the update's 2m columns as rows of one factorised system, not 2m back-solves per
            # iteration (Sherman-Morrison): same iterations, 1.3-2.5x less time per solve here
            opts["ipopt.limited_memory_aug_solver"] = "extended"
            if not warm:  # the update in the spline's variables only (NLP.quasi_newton_variables);
                # a warm re-solve keeps it over all of x: 16 iterations, not 26, for 3 weight steps
                # (tests/test_solve.py::test_warm_re_solves_keep_the_update_over_all_of_x)
                opts["pass_nonlinear_variables"] = True
                opts["nonlinear_variables"] = nlp.quasi_newton_variables.tolist()
        for k, v in {**(WARM_START if warm else {}), **self._args[2]}.items():
            opts[f"ipopt.{k}"] = v
        if nlp.kinematic:  # no compiled or mapped node in the graph: evaluate it as SX
            opts["expand"] = True
        d = {**nlp.nlp_dict(), "g": nlp.g[np.flatnonzero(rows).tolist()]}  # the rows IPOPT sees
        try:
            return ca.nlpsol("capaman", "ipopt", d, opts)
        except RuntimeError as exc:
            raise SolverError("build_failed", str(exc).splitlines()[-1]) from None

    def _exact_nlp(self) -> NLP:
        if self._exact is None:
            build = build_kinematic_nlp if self.nlp.kinematic else build_nlp
            self._exact = build(
                self.nlp.problem, self._args[0], nodes_per_span=self._args[1], hessian="exact"
            )
        return self._exact

    def _full_nlp(self) -> NLP:
        """The full NLP of a kinematic planner's problem (built on first need)."""
        if self._full is None:
            self._full = build_nlp(
                self.nlp.problem,
                self._args[0],
                nodes_per_span=self._args[1],
                hessian=self.nlp.hessian,
            )
        return self._full

    @property
    def problem(self) -> Problem:
        """The problem the NLP was built for."""
        return self.nlp.problem

    def solve(
        self,
        problem: Problem | None = None,
        *,
        guess: tuple[np.ndarray, float] | None = None,
        refine: int = 3,
        jerk_max: float | None = None,
    ) -> Solution:
        """Solve for ``problem`` (default: the one built for), from ``guess`` = (control
        points (3, n) [rad], Tt [s]) or the problem's initial trajectory.

        ``jerk_max`` [rad/s^3] bounds J (the epsilon-constraint studies): it is an upper
        bound on the jerk epigraph variable, so it too changes no graph.
        """
        problem = self.nlp.problem if problem is None else problem
        t_start = time.perf_counter()
        self.clock = {"ipopt": 0.0, "verification": 0.0}
        run, fallback, transcription = self._runs(problem, guess, refine, jerk_max)
        nlp, r = run.nlp, run.result
        if run.status in (Status.OPTIMAL, Status.ACCEPTABLE, Status.LIMIT_VIOLATED):
            pins = LiftPins.of(problem, jerk_bounded=jerk_max is not None)
            self._last = (nlp, run.control_points, run.travel_time, r, pins)
        info = IpoptInfo(
            name="ipopt",
            return_status=run.return_status,
            build_time_s=self.build_time,
            solve_time_s=time.perf_counter() - t_start,
            success=run.return_status in SUCCESS,
            iterations=run.iterations,
            passes=run.passes,
            hessian=nlp.hessian,
            fallback_from=fallback,
            nodes_per_span=len(nlp.nodes) // nlp.spline.spans,
            objective_nlp=float(r["f"]),
            compiled=nlp.compiled,
            transcription=transcription,
            timings={"build": self.build_time, **self.clock},
        )
        sol = self.as_solution(
            problem,
            run.control_points,
            run.travel_time,
            run.status,
            info,
            run.verification,
            active_constraints(nlp, r, run.x, run.bounds, jerk_max, problem.dwells),
        )
        sol.kkt = KKTPoint(
            x=run.x,
            p=run.p,
            lam_x=np.array(r["lam_x"]).ravel(),
            lam_g=np.array(r["lam_g"]).ravel(),
            f=float(r["f"]),
            hessian=nlp.hessian,
        )
        return sol

    def _runs(
        self,
        problem: Problem,
        guess: tuple[np.ndarray, float] | None,
        refine: int,
        jerk_max: float | None,
    ) -> tuple[IpoptRun, str | None, str]:
        """The runs of one solve, on this planner's NLP (or the full one where a kinematic
        transcription does not apply); after a failure, on the exact-Hessian NLP (``fallback``:
        the first run's return status); after a kinematic plan that breaks a left-out limit,
        on the full NLP from that plan. Returns (the last run, fallback, transcription).
        """
        first = (
            self.nlp if not self.nlp.kinematic or kinematic_eligible(problem) else self._full_nlp()
        )
        run = self._run(first, problem, guess, refine, jerk_max)
        fallback = None
        if self.fallback and run.status == Status.FAILED and first is self.nlp:
            fallback = run.return_status
            run = self._run(
                self._exact_nlp(), problem, guess, refine, jerk_max, run.passes, run.iterations
            )
        transcription = "kinematic" if run.nlp.kinematic else "full"
        if run.nlp.kinematic and needs_full(run):  # a left-out limit binds: the full NLP
            transcription = "kinematic, then full"
            start = (run.control_points, run.travel_time) if run.status != Status.FAILED else guess
            run = self._run(
                self._full_nlp(), problem, start, refine, jerk_max, run.passes, run.iterations
            )
        return run, fallback, transcription

    def _run(
        self,
        nlp: NLP,
        problem: Problem,
        guess: tuple[np.ndarray, float] | None,
        refine: int,
        jerk_max: float | None,
        passes: list[IpoptPass] | None = None,
        iters: int = 0,
    ) -> IpoptRun:
        """IPOPT, then the fine-grid check, tightening node bounds and warm-starting again
        while only torque/stroke limits are left between nodes (at most ``refine`` times).
        """
        p, (lbx, ubx, lbg, ubg), x0, rows, start = self._prepare(nlp, problem, guess, jerk_max)
        passes = [] if passes is None else list(passes)
        for k in range(refine + 1):
            while True:  # a failed warm start is repeated cold (and recorded)
                r, st = self._pass(nlp, rows, start, x0, p, (lbx, ubx, lbg, ubg))
                iters += int(st.get("iter_count", 0))
                if start is None or st["return_status"] in SUCCESS:
                    break
                passes.append(
                    IpoptPass(st["return_status"], int(st.get("iter_count", 0)), nlp.hessian, [])
                )
                start = None
            x = r["x"]
            cp, Tt = nlp.plan_of(x, p)
            t0 = time.perf_counter()
            ver = verify_machines(problem, nlp.model, cp, Tt, np.array(nlp.funcs["energies"](x, p)))
            self.clock["verification"] += time.perf_counter() - t0
            passes.append(
                IpoptPass(
                    return_status=st["return_status"],
                    iterations=int(st.get("iter_count", 0)),
                    hessian=nlp.hessian,
                    violated=list(ver.violated),
                )
            )
            fixable = set(ver.violated) <= {
                g for g in TIGHTENED if g in nlp.groups.entries and nlp.groups.entries[g][1][1] > 0
            }  # rows to tighten
            if st["return_status"] not in SUCCESS or ver.ok or not fixable or k == refine:
                break
            tighten(nlp, ver, lbg, ubg)
            x0 = x
            start = (x, r["lam_x"], r["lam_g"])  # warm: only bounds moved, by a little
        ret = st["return_status"]
        return IpoptRun(
            nlp=nlp,
            result=r,
            x=x,
            p=p,
            control_points=cp,
            travel_time=Tt,
            verification=ver,
            return_status=ret,
            status=_status(ret, ver.ok, problem),
            passes=passes,
            iterations=iters,
            bounds=(lbx, ubx, lbg, ubg),
        )

    def _prepare(
        self,
        nlp: NLP,
        problem: Problem,
        guess: tuple[np.ndarray, float] | None,
        jerk_max: float | None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...], np.ndarray, np.ndarray, Start | None]:
        """The numbers a run starts from: p, the bounds (lbx, ubx, lbg, ubg) with J's bound
        and the pinned lifts, x0 from ``guess`` (or the initial trajectory), the rows of g
        IPOPT is given, and the warm start when ``guess`` is this planner's last solution.
        """
        p, lbx, ubx, lbg, ubg, x0 = nlp.with_problem(problem)
        check_reference(problem, nlp.reference(p))
        if jerk_max is not None:
            ubx[nlp.blocks.slice("J")] = jerk_max / nlp.reference(p)[1]
        pins = LiftPins.of(problem, jerk_bounded=jerk_max is not None)
        pins.apply(nlp.blocks, nlp.groups, lbx, ubx, lbg, ubg)
        cp0, T0 = (
            nlp.initial_plan(problem)
            if guess is None
            else (np.asarray(guess[0], dtype=float), guess[1])
        )
        x0 = nlp.pack(cp0, T0, p, margin=START_MARGIN)
        pins.settle(nlp.blocks, x0, float(x0[nlp.blocks.slice("J")][0]))
        need = finite_rows(lbg, ubg)
        built = self._rows if nlp.kinematic == self.nlp.kinematic else finite_rows(nlp.lbg, nlp.ubg)
        rows = (need | built) & ~pins.freed_rows(nlp.groups)  # the built rows, any newly bounded
        start = self._warm_start(nlp, guess, pins)
        if start is not None:  # x exactly on the pins, J at least the plan's jerk
            start = (start[0].copy(), start[1].copy(), start[2])
            pins.settle(nlp.blocks, start[0], float(nlp.funcs["lifted"](start[0], p)[0]), start[1])
        return p, (lbx, ubx, lbg, ubg), x0, rows, start

    def _warm_start(
        self, nlp: NLP, guess: tuple[np.ndarray, float] | None, pins: LiftPins
    ) -> Start | None:
        """(x, lam_x, lam_g) of this planner's last solution when ``guess`` is that solution
        and its problem has these ``pins``. Across a change of pins (K3 = 0 fixes J and drops
        the jerk rows, K1 = 0 frees the power split) its multipliers belong to other rows and
        bounds: such warm starts ran into their iteration limit in the weight sweep (1427
        against 1182 iterations over its 66 points), so the run starts cold from ``guess``.
        """
        last = self._last
        if (
            guess is None
            or last is None
            or last[0] is not nlp
            or last[4] != pins
            or not np.array_equal(
                np.asarray(guess[1], dtype=float), np.asarray(last[2], dtype=float)
            )
            or not np.array_equal(np.asarray(guess[0], dtype=float), last[1])
        ):
            return None
        return last[3]["x"], last[3]["lam_x"], last[3]["lam_g"]

    def _pass(
        self,
        nlp: NLP,
        rows: np.ndarray,
        start: Start | None,
        x0: np.ndarray,
        p: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """One IPOPT run over ``rows`` of g (cold, or warm from ``start``);
        g, lam_g over all rows.
        """
        lbx, ubx, lbg, ubg = bounds
        solver = self._solver(nlp, rows, warm=start is not None)
        args: dict[str, Any] = {
            "x0": x0,
            "p": p,
            "lbx": lbx,
            "ubx": ubx,
            "lbg": lbg[rows],
            "ubg": ubg[rows],
        }
        if start is not None:
            args.update(x0=start[0], lam_x0=start[1], lam_g0=start[2][rows])
        t0 = time.perf_counter()
        out = solver(**args)
        self.clock["ipopt"] += time.perf_counter() - t0
        r: dict[str, Any] = {k: np.array(v).ravel() for k, v in out.items()}
        r["f"] = float(r["f"][0])
        if not rows.all():
            if id(nlp) not in self._g:
                self._g[id(nlp)] = ca.Function("g", [nlp.x, nlp.p], [nlp.g])
            gfun = self._g[id(nlp)]
            lam_g = np.zeros(rows.size)
            lam_g[rows] = r["lam_g"]
            r["lam_g"], r["g"] = lam_g, np.array(gfun(r["x"], p)).ravel()
        return r, solver.stats()

    def as_solution(
        self,
        problem: Problem,
        control_points: np.ndarray,
        travel_time: Any,
        status: Status,
        solver_info: SolverInfo,
        verification: Verification | None = None,
        active: list[ActiveConstraint] | None = None,
    ) -> Solution:
        """A :class:`~capaman_nlp.records.Solution` for any trajectory of this NLP's
        structure (verified here when ``verification`` is not given).
        """
        nlp = self.nlp
        if verification is None:
            x = nlp.pack(control_points, travel_time, nlp.with_problem(problem)[0])
            energies = np.array(nlp.funcs["energies"](x, parameter_values(problem, nlp.params)))
            verification = verify_machines(
                problem, nlp.model, control_points, travel_time, energies
            )
        p = parameter_values(problem, nlp.params)
        init = nlp.metrics(*nlp.initial_plan(problem), p)
        opt = nlp.metrics(control_points, travel_time, p)
        seg = np.asarray(travel_time, dtype=float) if nlp.task else None
        total = float(seg.sum()) + problem.dwell_time if seg is not None else float(travel_time)
        return Solution(
            problem=problem,
            model=nlp.model,
            status=status,
            solver=solver_info,
            segment_times=seg,
            control_points=np.asarray(control_points),
            travel_time=total,
            knots=nlp.spline.knots.copy(),
            degree=nlp.spline.degree,
            initial=init,
            optimal=opt,
            verification=verification,
            active_constraints=active or [],
        )


def _status(return_status: str, verified: bool, problem: Problem) -> Status:
    """The plan's status from IPOPT's word and the fine-grid check: optimal (or the
    acceptable level) only when verified, infeasible only when proven.
    """
    if return_status in SUCCESS:
        return SUCCESS[return_status] if verified else Status.LIMIT_VIOLATED
    proven = return_status in INFEASIBLE or ends_infeasible(problem)
    return Status.INFEASIBLE if proven else Status.FAILED
