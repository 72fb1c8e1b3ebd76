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

(c+, c-) = (1, 1) absolute work, (1, 0) motoring work, (1, -1) signed work (eq. 17).
E0, J0 are computed *inside the graph* from the initial control points and T0, so
f(initial) = 1 exactly and parametric sensitivities see their dependence on masses.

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

from ..exceptions import ProblemError
from ..model.bspline import ClampedBSpline
from ..model.dynamics import check_model
from ..problem import Problem
from ..records import Metrics
from .compiled import compiled_map, compiled_node_function
from .layout import Layout
from .nodes import node_map
from .numbers import bounds, check_compatible, parameter_layout, parameter_values


@dataclass
class NLP:
    """The symbolic NLP and its numeric data; :func:`capaman_nlp.solve` solves it."""

    problem: Problem
    model: str
    spline: ClampedBSpline
    nodes: np.ndarray             # (N,) u of the quadrature nodes
    weights: np.ndarray           # (N,) quadrature weights on [0, 1]
    points: np.ndarray            # (Nc,) u of the path-constraint points (nodes, then knots)
    x: ca.MX
    p: ca.MX
    f: ca.MX
    g: ca.MX
    blocks: Layout                # of x
    params: Layout                # of p
    groups: Layout                # of g
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    p0: np.ndarray
    scales: dict[str, float]
    hessian: str = "exact"
    funcs: dict[str, ca.Function] = field(default_factory=dict)
    compiled: bool = False        # the per-node physics runs as compiled C

    def nlp_dict(self) -> dict[str, Any]:
        """The ``{x, p, f, g}`` dict that ``casadi.nlpsol`` takes."""
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}

    # -------------------------------------------------------------- numeric helpers
    def control_points(self, x: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        """(3, n) full control points [rad] of a decision vector."""
        p = self.p0 if p is None else p
        return np.array(self.funcs["control_points"](x, p))

    def pack(self, control_points: np.ndarray, travel_time: float,
             p: np.ndarray | None = None, margin: float = 0.0) -> np.ndarray:
        """Decision vector of a trajectory (full (3, n) control points [rad], Tt [s]): the
        jerk epigraph at its tightest value and the power split exact (pp - pm = p, one of
        them zero), so the NLP's f there is the trajectory's f. With ``margin`` > 0 both
        halves of the split get ``margin`` mean |p| more (still feasible): what an
        interior-point start wants (from the exact split, warm starts took up to 20x
        more IPOPT iterations here).
        """
        p = self.p0 if p is None else p
        x = np.zeros(self.blocks.size)
        x[self.blocks.slice("cp")] = self.free(control_points)
        x[self.blocks.slice("Tt")] = travel_time
        jerk, power = (np.array(v).ravel() for v in self.funcs["lifted"](x, p))
        margin = margin * float(np.mean(np.abs(power))) if np.all(np.isfinite(power)) else 0.0
        x[self.blocks.slice("J")] = jerk[0]
        x[self.blocks.slice("pp")] = np.maximum(power, 0.0) + margin
        x[self.blocks.slice("pm")] = np.maximum(-power, 0.0) + margin
        return x

    def metrics(self, control_points: np.ndarray, travel_time: float,
                p: np.ndarray | None = None) -> Metrics:
        """f, E, Tt, J of a trajectory as the NLP sees them: E by the node quadrature, J
        exact, f = K1 E/E0 + K2 Tt/T0 + K3 J/J0 with E0, J0 of the initial trajectory by the
        same quadrature (so f(initial) = K1 + K2 + K3 exactly, and df*/dtheta of these
        numbers is what :mod:`capaman_nlp.sensitivities` computes).
        """
        p = self.p0 if p is None else p
        z = np.append(self.free(control_points), travel_time)
        E, Tt, J = (float(v) for v in self.funcs["terms"](z, p)[:3])
        K = p[self.params.slice("K")]
        T0 = float(p[self.params.slice("T0")][0])
        E0, J0 = self.reference(p)
        return Metrics(f=float(K[0] * E / E0 + K[1] * Tt / T0 + K[2] * J / J0), E=E, Tt=Tt, J=J)

    def reference(self, p: np.ndarray | None = None) -> tuple[float, float]:
        """(E0 [J], J0 [rad/s^3]) that normalise f: ``objective.reference`` where given,
        else those of the initial trajectory at T0, by the NLP's quadrature.
        """
        p = self.p0 if p is None else p
        cp0 = p[self.params.slice("cp0")].reshape(3, -1)
        T0 = float(p[self.params.slice("T0")][0])
        E0, _, J0, _ = self.funcs["terms"](np.append(self.free(cp0), T0), p)
        ref = p[self.params.slice("ref")]
        return (float(ref[0]) if ref[0] > 0 else float(E0)), (float(ref[1]) if ref[1] > 0 else float(J0))

    def free(self, control_points: np.ndarray) -> np.ndarray:
        """The free control points (row-major) of full (3, n) control points [rad]."""
        m = self.fixed_ends
        return np.asarray(control_points)[:, m:-m].ravel()

    @property
    def fixed_ends(self) -> int:
        """Control points fixed at each end (3: v = a = 0; 2: v = 0)."""
        return (self.spline.n - self.blocks.entries["cp"][1][1]) // 2

    def with_problem(self, problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray, np.ndarray, np.ndarray]:
        """(p, lbx, ubx, lbg, ubg, x0) of another problem with the same structure."""
        check_compatible(self.spline, len(self.nodes), problem, self.problem.trajectory.boundary)
        p = parameter_values(problem, self.params)
        lbx, ubx, lbg, ubg = bounds(problem, self.blocks, self.groups, self.scales)
        x0 = self.pack(problem.initial_control_points_rad, problem.trajectory.initial_time, p)
        return p, lbx, ubx, lbg, ubg, x0


def kinematic_scale(problem: Problem, kind: str) -> float:
    """Scale of a kinematic-limit group: its largest finite limit (1 when there is none)."""
    lim = problem.kinematic_limits("jerk" if kind == "jerk_limit" else kind)
    finite = lim[np.isfinite(lim)]
    return float(finite.max()) if finite.size else 1.0


def kinematic_groups(cp: Any, Tt: Any, A: list[Any], D3: Any, scales: dict[str, float],
                     rowmajor: Any) -> dict[str, tuple[int, int, Any]]:
    """Crank rates [rad/s] and accelerations [rad/s^2] at the constraint points (columns of
    A[1], A[2]) and the exact per-span jerks [rad/s^3] (D3), each divided by its scale:
    linear in the control points for a given Tt.
    """
    vel = ca.mtimes(cp, A[1]) / Tt
    acc = ca.mtimes(cp, A[2]) / Tt ** 2
    jrk = ca.mtimes(cp, D3.T) / Tt ** 3
    return {"velocity": (3, vel.shape[1], rowmajor(vel / scales["velocity"])),
            "acceleration": (3, acc.shape[1], rowmajor(acc / scales["acceleration"])),
            "jerk_limit": (3, jrk.shape[1], rowmajor(jrk / scales["jerk_limit"]))}


def build_nlp(problem: Problem, model: str = "complete", *, nodes_per_span: int | None = None,
              hessian: str = "exact", compiled: bool = True) -> NLP:
    """Build the NLP of ``problem`` (see module doc).

    Args:
        problem: validated problem; model: ``"simplified"`` or ``"complete"``;
        nodes_per_span: Gauss-Legendre nodes per knot span (default from the problem);
        hessian: ``"exact"`` or ``"limited-memory"`` (stored for the solver).

    Returns:
        :class:`NLP` with symbols, bounds, parameters and the initial guess.

    Long because the graph is one derivation, top to bottom, in the order of the module
    doc: nodes, E0 and J0, the objective, the scaled constraint groups, the GA's reduced
    problem; split, its pieces would pass a dozen symbols each.
    """
    check_model(model)
    if hessian not in ("exact", "limited-memory"):
        raise ProblemError("hessian", hessian, "must be 'exact' or 'limited-memory'")
    nps = problem.transcription.nodes_per_span if nodes_per_span is None else nodes_per_span
    if nodes_per_span is not None:
        problem = problem.replace({"transcription.nodes_per_span": nps})
    spline = ClampedBSpline(problem.trajectory.control_points, problem.trajectory.degree)
    n = spline.n
    u, w = spline.gauss_nodes(nps)
    N = len(u)
    # Path constraints hold at the quadrature nodes and at the knots, t = 0 and t = Tt
    # included: the accelerations, hence the torques, peak at the ends of the motion,
    # which Gauss nodes never touch.
    uc = np.concatenate([u, spline.breakpoints])
    Nc = len(uc)
    m = problem.trajectory.fixed_ends                    # 3: v = a = 0 at the ends; 2: v = 0
    nf = n - 2 * m
    blocks = Layout.of({"cp": (3, nf), "Tt": (1, 1), "J": (1, 1), "pp": (3, N), "pm": (3, N)})
    params = parameter_layout(n)
    x, p = ca.MX.sym("x", blocks.size), ca.MX.sym("p", params.size)
    pm_, start, end = params.get(p, "model").T, params.get(p, "start").T, params.get(p, "end").T
    K, T0, ce = params.get(p, "K"), params.get(p, "T0"), params.get(p, "energy")
    Tt = blocks.get(x, "Tt")
    cp = ca.horzcat(*[start] * m, blocks.get(x, "cp"), *[end] * m)          # (3, n)
    A = [ca.sparsify(ca.DM(spline.basis_matrix(uc, k).T)) for k in range(3)]   # (n, Nc), sparse: the support
    D3 = ca.sparsify(ca.DM(spline.span_jerk_matrix()))                      # (n-3, n)
    # compiled per-node derivatives (with the Hessian of the weighted outputs for the exact NLP)
    compiled_fun = compiled_node_function(model, second_order=hessian == "exact") if compiled else None
    if compiled_fun is not None:
        node = compiled_map(compiled_fun, n, A)
    else:
        node = node_map(model, n, [np.array(a) for a in A], custom_jacobian=hessian == "limited-memory")
    wdm = ca.DM(w).T

    def power(cpts: Any, T: Any) -> tuple[Any, Any, Any, Any]:
        """Power tau_i alpha_i' [W] at the N quadrature nodes (3, N); torques, strokes
        (3, Nc) and reach (2, Nc) at the Nc constraint points.
        """
        pw_, tau_, s_, reach_ = node(cpts, T, pm_)
        return pw_[:, :N], tau_, s_, reach_

    cp0 = params.get(p, "cp0")
    pw0, _, _, _ = power(cp0, T0)
    E0 = T0 * ca.sum2(wdm * ca.sum1(ce[0] * ca.fmax(pw0, 0) + ce[1] * ca.fmax(-pw0, 0)))
    J0 = ca.mmax(ca.fabs(ca.mtimes(cp0, D3.T))) / T0 ** 3
    ref = params.get(p, "ref")                       # objective.reference, 0 where not given
    E0 = ca.if_else(ref[0] > 0, ref[0], E0)
    J0 = ca.if_else(ref[1] > 0, ref[1], J0)
    pw, tau, s, reach = power(cp, Tt)
    pp, pmn = blocks.get(x, "pp"), blocks.get(x, "pm")
    e_norm = Tt / T0 * ca.sum2(wdm * ca.sum1(ce[0] * pp + ce[1] * pmn))
    jerk = ca.mtimes(cp, D3.T) / (Tt ** 3 * J0)                             # (3, n-3), J/J0
    Jv = blocks.get(x, "J")
    f = K[0] * e_norm + K[1] * Tt / T0 + K[2] * Jv

    # Scales make every constraint O(1) for IPOPT: torque by the problem's limits (or the
    # gravity torque of the platform), strokes by the stroke range.
    geo, mas = problem.geometry, problem.masses
    tl = problem.torque_limits
    finite = np.abs(tl[np.isfinite(tl)])
    tau_scale = float(finite.max()) if finite.size else float(
        (mas.platform + 6 * mas.crank + 3 * mas.coupler + 3 * mas.bar) * problem.gravity * geo.b)
    s_scale = float(max(abs(geo.stroke[0]), abs(geo.stroke[1])))
    scales = {"torque": tau_scale, "stroke": s_scale,
              **{k: kinematic_scale(problem, k) for k in ("velocity", "acceleration", "jerk_limit")}}

    def rowmajor(m: Any) -> Any:
        return ca.vec(m.T)

    g_parts = {
        "power": (3, N, rowmajor(pp - pmn - pw * T0 / E0)),
        "jerk": (2 * 3, n - 3, ca.vertcat(rowmajor(jerk - Jv), rowmajor(-jerk - Jv))),
        "torque": (3, Nc, rowmajor(tau / tau_scale)),
        "stroke": (3, Nc, rowmajor(s / s_scale)),
        "reach": (2, Nc, rowmajor(reach)),
        **kinematic_groups(cp, Tt, A, D3, scales, rowmajor),
    }
    groups = Layout.of({k: (r, c) for k, (r, c, _) in g_parts.items()})
    g = ca.vertcat(*[e for _, _, e in g_parts.values()])
    lbx, ubx, lbg, ubg = bounds(problem, blocks, groups, scales)
    # E by the quadrature of the node power itself (not of the split, which is only tight
    # at an optimum with K1 > 0), for reporting and the quadrature-vs-fine-grid check.
    e_quad = Tt * ca.sum2(wdm * ca.sum1(ce[0] * ca.fmax(pw, 0) + ce[1] * ca.fmax(-pw, 0)))
    # The reduced problem of the GA and the baselines: z = (free control points, Tt) ->
    # E (node quadrature), Tt, J and the path constraints in the rows (and scaling) of
    # the torque, stroke and reach groups. No E0 inside: it is constant per problem.
    z = ca.MX.sym("z", 3 * nf + 1)
    cpz = ca.horzcat(*[start] * m, ca.reshape(z[:-1], nf, 3).T, *[end] * m)
    pwz, tauz, sz, reachz = power(cpz, z[-1])
    kin = kinematic_groups(cpz, z[-1], A, D3, scales, rowmajor)
    terms = [z[-1] * ca.sum2(wdm * ca.sum1(ce[0] * ca.fmax(pwz, 0) + ce[1] * ca.fmax(-pwz, 0))),
             z[-1], ca.mmax(ca.fabs(ca.mtimes(cpz, D3.T))) / z[-1] ** 3,
             ca.vertcat(rowmajor(tauz / tau_scale), rowmajor(sz / s_scale), rowmajor(reachz),
                        *[e for _, _, e in kin.values()])]
    funcs = {
        "terms": ca.Function("terms", [z, p], terms, ["z", "p"], ["E", "Tt", "J", "path"]),
        "control_points": ca.Function("control_points", [x, p], [cp]),
        "lifted": ca.Function("lifted", [x, p], [ca.mmax(ca.fabs(jerk)), rowmajor(pw * T0 / E0)]),
        "metrics": ca.Function("metrics", [x, p], [f, e_quad, Tt, ca.mmax(ca.fabs(jerk)) * J0, E0, J0],
                               ["x", "p"], ["f", "E", "Tt", "J", "E0", "J0"]),
    }
    nlp = NLP(problem=problem, model=model, spline=spline, nodes=u, weights=w, points=uc, x=x, p=p, f=f,
              g=g, blocks=blocks, params=params, groups=groups, lbx=lbx, ubx=ubx, lbg=lbg,
              ubg=ubg, x0=np.zeros(blocks.size), p0=parameter_values(problem, params),
              scales=scales, hessian=hessian, funcs=funcs, compiled=compiled_fun is not None)
    nlp.x0 = nlp.pack(problem.initial_control_points_rad, problem.trajectory.initial_time)
    return nlp
