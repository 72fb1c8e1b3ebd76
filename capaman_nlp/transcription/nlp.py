"""Transcription of the planning problem into a CasADi NLP (build only, no solve).

Decision vector x (named blocks, see :attr:`NLP.blocks`):

* ``cp``      (3, n - 2m) free control points p_m .. p_(n-m-1) [rad]; the first and last m
  are eliminated (m = 3: v = a = 0 at both ends, ``trajectory.boundary: acceleration``;
  m = 2: v = 0 only, the paper's ``velocity``).
* ``Tt``      travel time [s].
* ``J``       jerk epigraph, J / J0 [-].
* ``pp``, ``pm`` (3, N) normalised power split at the N Gauss-Legendre nodes:
  pp - pm = tau_i alpha_i' T0 / E0,  pp, pm >= 0  (exact |p| = pp + pm at the optimum).

Objective, eq. (15) with the energy integral by quadrature on u = t / Tt:

    f = K1 E/E0 + K2 Tt/T0 + K3 J/J0,   E/E0 = Tt/T0 sum_k w_k sum_i (c+ pp_ik + c- pm_ik),

(c+, c-) = (1, 1) absolute work, (1, 0) motoring work, (1, -1) signed work (eq. 17),
(1, -eta) per leg the electrical energy from the supply (p then is the motors' electrical
power, :mod:`.motors`). E0, J0 are computed *inside the graph* from the initial control
points and T0, so f(initial) = 1 exactly and parametric sensitivities see their
dependence on masses. E0 is the magnitude: a signed energy (signed work, or a supply
energy with regeneration, of a lowering move) can be negative, and dividing by it would
turn minimising E into maximising it.

A task (waypoints, stops, a cycle; :mod:`.segments`, built by :mod:`.build`) has S
segments: ``cp`` holds every segment's free control points, ``Tt`` the S segment times,
``va`` the rate and acceleration at each fly-through point, ``pp``/``pm`` (3, S N); each
group below is concatenated over the segments, and ``hull``, ``window`` and ``task_time``
are added. A single move is the case S = 1 with the blocks above.

Constraints g (named groups, see :attr:`NLP.groups`): the power split (equalities),
the jerk epigraph +-D3 p / (Tt^3 J0) <= J per span and leg, torques / tau_scale,
strokes / s_scale and the reachability margins (1 - w1^2 - w2^2, 1 - sin^2 theta) at
every quadrature node and every knot (t = 0 and Tt included, where torques peak).
Crank-angle limits are bounds on the control points (convex hull: they then hold for
all t); Tt limits are bounds on Tt. Everything that a sweep changes
(model parameters, start/end, weights, T0, energy mode) is the parameter vector;
every limit is a bound. So one built NLP (and one solver) serves a whole sweep.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..model.bspline import ClampedBSpline
from ..problem import Problem
from ..records import Metrics
from .layout import Layout
from .parameters import bounds, check_compatible, machine_sets, parameter_values
from .segments import SegmentLayout

#: A plan: full control points (3, n) and Tt [s] of a single move, or (S, 3, n) and the
#: segment times (S,) [s] of a task.
Plan = tuple[np.ndarray, "float | np.ndarray"]

#: The blocks of x the spline is made of: the free control points, the segment times and a
#: task's junction states. The dynamics, the kinematic rows and E0/J0 depend on x through
#: them alone; J, the power split and Ew enter f and g linearly, but for the product
#: T_k/T0 * (pp, pm) of the energy quadrature (see :attr:`NLP.quasi_newton_variables`).
SPLINE_BLOCKS = ("cp", "Tt", "va")


@dataclass
class NLP:
    """The symbolic NLP and its numeric data; :func:`capaman_nlp.solve` solves it."""

    problem: Problem
    model: str
    spline: ClampedBSpline
    nodes: np.ndarray  # (N,) u of the quadrature nodes
    weights: np.ndarray  # (N,) quadrature weights on [0, 1]
    points: np.ndarray  # (Nc,) u of the path-constraint points (nodes, then knots)
    x: Any  # ca.MX; ca.SX for the kinematic NLP (.kinematic)
    p: Any  # the same kind as x
    f: Any
    g: Any
    blocks: Layout  # of x
    params: Layout  # of p
    groups: Layout  # of g
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    p0: np.ndarray
    scales: dict[str, np.ndarray]  # (3,) per leg of each scaled path group (.scaling)
    hessian: str = "exact"
    funcs: dict[str, ca.Function] = field(default_factory=dict)
    compiled: bool = False  # the per-node physics runs as compiled C
    segments: SegmentLayout | None = None  # how the task's segments sit in x
    machines: tuple[str, ...] = (
        "nominal",
    )  # the scenarios every path group holds on, in column order
    kinematic: bool = False  # the dynamic rows left out (.kinematic); IPOPT's graph is then pure SX

    @property
    def task(self) -> bool:
        """A task (several segments or a cycle) rather than a single move."""
        return "T0s" in self.params.entries

    def nlp_dict(self) -> dict[str, Any]:
        """The ``{x, p, f, g}`` dict that ``casadi.nlpsol`` takes."""
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}

    @property
    def quasi_newton_variables(self) -> np.ndarray:
        """(x.size,) bool: the variables of :data:`SPLINE_BLOCKS`, the subspace in which the
        limited-memory Hessian is built (IPOPT's ``nonlinear_variables``).

        The other blocks carry no curvature of the dynamics: their only second derivative
        is the constant K1 w_k c/T0 of T_k * (pp, pm) in E/E0, which the quasi-Newton model
        then leaves out. An L-BFGS model over all of x spends its few pairs on the ~6N lifts
        of the power split as well, and its steps in the control points stay short: from
        the initial trajectory, bench_iterations' counts grew with n up to 187 (at n = 12),
        against 81 at most this way, with the same optima. The planner passes it to cold
        solves; a warm re-solve, which starts at an optimum, converges faster with the update
        over all of x (:meth:`~capaman_nlp.planning.planner.Planner._ipopt`). The exact
        Hessian is not affected.
        """
        mask = np.zeros(self.blocks.size, dtype=bool)
        for name in SPLINE_BLOCKS:
            if name in self.blocks.entries:
                mask[self.blocks.slice(name)] = True
        return mask

    # -------------------------------------------------------------- numeric helpers
    def control_points(self, x: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        """Full control points [rad] of a decision vector: (3, n), or (S, 3, n) for a task."""
        p = self.p0 if p is None else p
        cp = np.array(self.funcs["control_points"](x, p))
        if not self.task:
            return cp
        n = self.spline.n
        return np.stack([cp[:, k * n : (k + 1) * n] for k in range(cp.shape[1] // n)])

    def plan_of(self, x: np.ndarray, p: np.ndarray | None = None) -> Plan:
        """(control points, Tt [s] or segment times (S,) [s]) of a decision vector."""
        T = np.asarray(x[self.blocks.slice("Tt")], dtype=float)
        return self.control_points(x, p), (T.copy() if self.task else float(T[0]))

    def initial_plan(self, problem: Problem) -> Plan:
        """The problem's initial trajectory (single move) or initial task."""
        if self.task:
            return problem.initial_task_control_points, problem.initial_segment_times
        return problem.initial_control_points_rad, problem.trajectory.initial_time

    def to_z(self, control_points: np.ndarray, travel_time: float | np.ndarray) -> np.ndarray:
        """The reduced vector z (free control points, junction states, segment times) of a
        plan: the GA's individual and the argument of ``funcs['terms']``.
        """
        if not self.task:
            return np.append(self.free(control_points), travel_time)
        assert self.segments is not None
        cp, T = np.asarray(control_points), np.asarray(travel_time, dtype=float)
        states = self.segments.junction_states(self.spline, cp, T)
        return np.concatenate([self.segments.free_of(cp).ravel(), states.ravel(), T])

    def pack_z(self, z: np.ndarray, p: np.ndarray | None = None, margin: float = 0.0) -> np.ndarray:
        """Decision vector of a reduced vector z: the jerk epigraph at its tightest value and
        the power split exact (pp - pm = p, one of them zero), so the NLP's f there is the
        plan's f. With ``margin`` > 0 both halves of the split get ``margin`` mean |p| more
        (still feasible): what an interior-point start wants (from the exact split, warm
        starts took up to 20x more IPOPT iterations here).
        """
        p = self.p0 if p is None else p
        b = self.blocks
        x = np.zeros(b.size)
        ncp = b.slice("cp").stop - b.slice("cp").start
        S = b.slice("Tt").stop - b.slice("Tt").start
        x[b.slice("cp")] = z[:ncp]
        if "va" in b.entries:
            x[b.slice("va")] = z[ncp : len(z) - S]
        x[b.slice("Tt")] = z[len(z) - S :]
        jerk, power = (np.array(v).ravel() for v in self.funcs["lifted"](x, p))
        margin = (
            margin * float(np.mean(np.abs(power)))
            if power.size and np.all(np.isfinite(power))
            else 0.0
        )
        x[b.slice("J")] = jerk[0]
        x[b.slice("pp")] = np.maximum(power, 0.0) + margin
        x[b.slice("pm")] = np.maximum(-power, 0.0) + margin
        if "Ew" in b.entries:  # the worst energy's epigraph at its tightest (+ the margin's share)
            e = float(np.max(np.array(self.funcs["epigraph"](x, p))))
            x[b.slice("Ew")] = e + (1e-3 * abs(e) if margin else 0.0)
        return x

    def columns(self, group: str) -> tuple[tuple[str, ...], int]:
        """(names of its machines, columns of one machine) of path group ``group``: its
        columns hold the nominal machine's points, then each scenario's where that group
        is imposed on it (:func:`.parameters.machine_sets`).
        """
        idx = machine_sets(self.problem)[group]
        return tuple(self.machines[k] for k in idx), self.groups.entries[group][1][1] // len(idx)

    def tight(self, x: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        """``x`` with its lifted variables at their exact values: J = max |jerk| / J0, the
        power split exact. A solve may leave them elsewhere where they cost nothing (the
        pins of :mod:`.lift_pins`: J = 0 at K3 = 0, pm = 0 at eta = 1); derivatives in the
        parameters (K3, eta) need their values of the plan.
        """
        return self.pack_z(np.array(self.funcs["z_of_x"](x)).ravel(), p)

    def pack(
        self,
        control_points: np.ndarray,
        travel_time: float | np.ndarray,
        p: np.ndarray | None = None,
        margin: float = 0.0,
    ) -> np.ndarray:
        """Decision vector of a plan (see :meth:`pack_z`)."""
        return self.pack_z(self.to_z(control_points, travel_time), p, margin)

    def metrics(
        self,
        control_points: np.ndarray,
        travel_time: float | np.ndarray,
        p: np.ndarray | None = None,
    ) -> Metrics:
        """f, E, Tt, J of a plan as the NLP sees them: E by the node quadrature (dwell at
        the stops included), Tt the whole time, J exact, f = K1 E/E0 + K2 Tt/T0 + K3 J/J0
        with E0, J0 of the initial plan by the same quadrature (so f(initial) = K1 + K2 + K3
        exactly, and df*/dtheta of these numbers is what :mod:`capaman_nlp.sensitivities`
        computes); T0 includes the dwell.
        """
        p = self.p0 if p is None else p
        E, Tt, J = (
            float(v) for v in self.funcs["terms"](self.to_z(control_points, travel_time), p)[:3]
        )
        K = p[self.params.slice("K")]
        T0 = float(p[self.params.slice("T0")][0]) + (
            float(np.sum(p[self.params.slice("dwell")])) if self.task else 0.0
        )
        E0, J0 = self.reference(p)
        return Metrics(f=float(K[0] * E / E0 + K[1] * Tt / T0 + K[2] * J / J0), E=E, Tt=Tt, J=J)

    def reference(self, p: np.ndarray | None = None) -> tuple[float, float]:
        """(E0 [J], J0 [rad/s^3]) that normalise f: ``objective.reference`` where given,
        else those of the initial plan, by the NLP's quadrature.
        """
        p = self.p0 if p is None else p
        cp0 = p[self.params.slice("cp0")].reshape(3, -1)
        plan0: tuple[np.ndarray, Any]
        if self.task:
            n = self.spline.n
            plan0 = (
                np.stack([cp0[:, k * n : (k + 1) * n] for k in range(cp0.shape[1] // n)]),
                p[self.params.slice("T0s")],
            )
        else:
            plan0 = (cp0, float(p[self.params.slice("T0")][0]))
        E0, _, J0, _ = self.funcs["terms"](self.to_z(*plan0), p)
        ref = p[self.params.slice("ref")]
        return (float(ref[0]) if ref[0] > 0 else abs(float(E0))), (
            float(ref[1]) if ref[1] > 0 else float(J0)
        )

    def free(self, control_points: np.ndarray) -> np.ndarray:
        """The free control points (row-major) of full control points [rad]."""
        if self.task:
            assert self.segments is not None
            return self.segments.free_of(control_points).ravel()
        m = self.fixed_ends
        return np.asarray(control_points)[:, m:-m].ravel()

    @property
    def fixed_ends(self) -> int:
        """Control points fixed at each end of a single move (3: v = a = 0; 2: v = 0)."""
        return self.problem.trajectory.fixed_ends

    def with_problem(
        self, problem: Problem
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(p, lbx, ubx, lbg, ubg, x0) of another problem with the same structure."""
        check_compatible(problem, self.problem)
        p = parameter_values(problem, self.params)
        lbx, ubx, lbg, ubg = bounds(problem, self.blocks, self.groups, self.scales)
        x0 = self.pack(*self.initial_plan(problem), p)
        return p, lbx, ubx, lbg, ubg, x0
