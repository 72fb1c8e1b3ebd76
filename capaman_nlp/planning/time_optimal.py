"""Minimum time under kinematic limits, solved exactly by a few linear programs.

The problem (one rest-to-rest move, f = K2 Tt/T0): the smallest T in [tmin, tmax] and
control points p_i (n,) of each leg i, the ``f`` first and last fixed by the ends, with

    |alpha_i'|   = |B1(u) p_i| / T   <= v_i   for every u in [0, 1],
    |alpha_i''|  = |B2(u) p_i| / T^2 <= a_i   (at the knots: alpha'' is piecewise linear),
    |alpha_i'''| = |D3 p_i| / T^3    <= j_i   (per span: exact for the cubic),
    lo_i <= p_i <= hi_i                       (the crank box on the control points),

u = t / T. The legs share only T, so T* = max_i T_i*, each leg's own minimum. For a fixed
T every row of a leg is linear in p_i, and its feasible set only grows with T, so T_i* is
the root of the decreasing function

    g_i(T) = min over p_i, s of s   subject to   row_r(p_i) <= lim_r (T^k_r + s T_ref^k_r),

the least relative excess a plan of the leg must accept at T (k_r = 1, 2, 3 for the
velocity, acceleration and jerk rows). LP duality with the optimal duals y_r <= 0 at T_k
gives, for every T,

    g_i(T) >= L(T) = g_i(T_k) + sum_r y_r lim_r (T^k_r - T_k^k_r) / nu_r

(nu_r the row's norm), a decreasing cubic, so its root T_{k+1} satisfies
T_k < T_{k+1} <= T_i*: steps from below that never overshoot and end at T_i* (a dual
vertex serves once; a handful of LPs). Each LP differs from the last in its row bounds,
so HiGHS re-solves from the last basis (:mod:`.linear_program`). A leg is stepped only
from the largest time found so far, and not at all when it already fits there.

Velocity holds at sample points (the knots and :data:`VELOCITY_SAMPLES` of each span).
Once g_i(T) = 0 the exact largest |alpha_i'| of every span (a quadratic's vertex) is
checked; a vertex over the limit by more than :data:`CUT_TOL` joins the samples with its
neighbours (a cut) and the steps resume from T, still a lower bound. At T* each leg's
plan is the one that minimises its s (the most relative margin it can keep), and T is
stretched by the exact worst ratio (of the velocities, the square root of the
accelerations', the cube root of the jerks'), which makes the plan feasible to round-off:
T <= T_lower (1 + CUT_TOL), T_lower proven.

The dynamic limits (torques, strokes, reach, motors) are not rows here: the planner checks
the plan on the model's fine grid and solves the NLP where one of them binds.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ..model.bspline import ClampedBSpline, spline_of
from ..problem import Problem
from .linear_program import LinearProgram, LPResult

__all__ = ["Binding", "TimeOptimalPlan", "plan_min_time", "time_optimal_eligible"]

KINDS = ("velocity", "acceleration", "jerk")
G_TOL = 1e-11  # relative excess at which g(T) counts as 0
#: Relative excess of an exact span maximum of |alpha'| that adds a cut; it also bounds
#: the final stretch of T: T <= T_lower (1 + CUT_TOL).
CUT_TOL = 1e-5
MAX_LPS = 150  # per program (the legs that share their limits)
#: Rounds of cuts per leg and time; past them T is stretched all the same (exactly
#: feasible, the gap to the lower bound then over CUT_TOL, and reported).
MAX_CUT_ROUNDS = 12
#: Where a cut adds rows beside the vertex, as shares of its span.
CUT_OFFSETS = (-1 / 4, -1 / 16, -1 / 64, 1 / 64, 1 / 16, 1 / 4)
#: Where in each span (x in (0, 1)) the velocity rows are, beside the knots.
VELOCITY_SAMPLES = (0.5,)


@dataclass(frozen=True)
class Binding:
    """A row that binds at T*: ``kind`` (velocity, acceleration, jerk, or time for the
    lower time limit), ``leg`` (0-based; -1 for time), ``side`` (``hi`` / ``lo``), ``u``
    (normalised time of the row; a jerk row's span start), ``span`` (0-based), ``dT_dlimit``
    (dT*/d(limit), s per unit of the limit) and ``dual`` (|y|, the LP's).
    """

    kind: str
    leg: int
    side: str
    u: float
    span: int
    dT_dlimit: float
    dual: float


@dataclass(frozen=True)
class TimeOptimalPlan:
    """The answer: ``control_points`` (3, n) [rad], ``travel_time`` T [s], ``lower_bound``
    [s] (proven: no plan of these limits is faster), ``status`` (``optimal``,
    ``infeasible``: even tmax is too short, or ``failed``), the LPs solved, the velocity
    rows cut in, the LP backend, and the rows that bind.
    """

    control_points: np.ndarray
    travel_time: float
    lower_bound: float
    status: str
    lps: int
    cuts: int
    backend: str
    binding: list[Binding] = field(default_factory=list)


def time_optimal_eligible(problem: Problem) -> bool:
    """Whether ``problem`` is a minimum-time move this module solves: weights (0, K2 > 0, 0),
    one machine, a single rest-to-rest move of a cubic, some finite kinematic limit, and
    ends inside the crank box.
    """
    K = problem.objective.weights
    lim = problem.alpha_limits_rad
    ends = np.stack([problem.start_rad, problem.end_rad], axis=1)
    return (
        K[0] == 0.0
        and K[2] == 0.0
        and K[1] > 0.0
        and len(problem.machines) == 1
        and not problem.is_task
        and problem.trajectory.degree == 3
        and any(np.isfinite(problem.kinematic_limits(k)).any() for k in KINDS)
        and bool(np.all((ends >= lim[:, :1]) & (ends <= lim[:, 1:])))
    )


def _spline(n: int) -> ClampedBSpline:
    """The cubic with ``n`` control points (the shared instance)."""
    return spline_of(n, 3)


@lru_cache(maxsize=32)
def _spline_rows(n: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The cubic with ``n`` control points: kind -> (M, u, span), M p the kind's derivative
    in u at the row points u of spans ``span``: velocity at the knots and at
    :data:`VELOCITY_SAMPLES` of every span, acceleration at the knots, jerk per span; and
    ``peaks``: alpha' at each span's start, middle and end (:func:`velocity_peaks`).
    """
    sp = _spline(n)
    b, spans = sp.breakpoints, np.arange(sp.spans)
    at_knots = np.minimum(np.arange(len(b)), sp.spans - 1)
    inner = [b[:-1] + (b[1:] - b[:-1]) * x for x in VELOCITY_SAMPLES]
    uv = np.concatenate([b, *inner])
    sv = np.concatenate([at_knots, *[spans] * len(inner)])
    thirds = np.stack([b[:-1], (b[:-1] + b[1:]) / 2, b[1:]], axis=1).ravel()
    return {
        "velocity": (sp.basis_matrix(uv, 1), uv, sv),
        "acceleration": (sp.basis_matrix(b, 2), b, at_knots),
        "jerk": (sp.span_jerk_matrix(), b[:-1], spans),
        "peaks": (sp.basis_matrix(thirds, 1), thirds, np.repeat(spans, 3)),
    }


def velocity_peaks(n: int, cp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact largest |alpha'(u)| (in u: times 1/T for rad/s) on each span of one leg's
    control points ``cp`` (n,), and where: ((spans,) values, (spans,) u). On a span alpha'
    is a quadratic q(x) = q0 + B x + C x^2 of the span's own x in [0, 1]; its extremes are
    its ends and, when 0 < -B/2C < 1, its vertex.
    """
    P, start, width = _peak_data(n)
    q = (P @ cp).reshape(-1, 3)
    q0, qm, q1 = q[:, 0], q[:, 1], q[:, 2]
    B, C = 4 * qm - 3 * q0 - q1, 2 * (q0 + q1) - 4 * qm
    with np.errstate(divide="ignore", invalid="ignore"):  # C = 0: inf or nan, no vertex
        xv = -B / (2 * C)
        inside = (xv > 0) & (xv < 1)
        vertex = np.where(inside, np.abs(q0 + (B + C * xv) * xv), 0.0)
    e0, e1 = np.abs(q0), np.abs(q1)
    ends = np.maximum(e0, e1)
    at_vertex = vertex > ends
    x = np.where(at_vertex, xv, (e1 > e0).astype(float))
    return np.where(at_vertex, vertex, ends), start + x * width


@lru_cache(maxsize=32)
def _peak_data(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the (3 spans, n) map to alpha' at each span's start, middle and end, the spans'
    starts, their widths), in u.
    """
    b = _spline(n).breakpoints
    return _spline_rows(n)["peaks"][0], b[:-1], np.diff(b)


def _pieces(M: np.ndarray, f: int, u: np.ndarray, span: np.ndarray) -> tuple[np.ndarray, ...]:
    """What every leg's rows of M share: (the free columns of M over their norms nu, nu,
    the row sums of the ``f`` fixed columns at each end, u, span), and the same row sums of
    the rows the ends alone fix (nu = 0): those are no LP rows but a floor on T (zero at a
    rest end, where v = 0; not at the middle knot of the fewest control points).
    """
    n = M.shape[1]
    free = M[:, f : n - f]
    nu = np.sqrt(np.einsum("ij,ij->i", free, free))
    keep = nu > 1e-12 * max(float(np.abs(M).max()), 1.0)
    s0, s1 = M[:, :f].sum(axis=1), M[:, n - f :].sum(axis=1)
    return (
        free[keep] / nu[keep, None],
        nu[keep],
        s0[keep],
        s1[keep],
        u[keep],
        span[keep],
        s0[~keep],
        s1[~keep],
    )


@lru_cache(maxsize=64)
def _initial_pieces(n: int, f: int, kind: str) -> tuple[np.ndarray, ...]:
    """:func:`_pieces` of a kind's initial rows (:func:`_spline_rows`), made once."""
    M, u, span = _spline_rows(n)[kind]
    return _pieces(M, f, u, span)


class _Program:
    """The LP of the legs that share their limits (module doc): columns z (a leg's nz free
    control points) and s; rows (a_r z - lim_r T_ref^k s) / nu_r <= u_r(T) = (lim_r T^k -
    c_r) / nu_r. The rows are the same for those legs: only c_r, the share of the fixed
    control points (the leg's ends), and the crank box differ, so one HiGHS model serves
    them all, each leg's solve hot from the basis of the last, and a cut made for one leg
    is a row for every leg (another sample of the same limit).
    """

    def __init__(self, problem: Problem, leg: int, t_ref: float, backend: str | None) -> None:
        tr = problem.trajectory
        self.n, self.f, self.t_ref = tr.control_points, tr.fixed_ends, t_ref
        self.nz = self.n - 2 * self.f
        self.limits = {k: float(problem.kinematic_limits(k)[leg]) for k in KINDS}
        self.meta = np.zeros((7, 0))  # per row: k, sign, lim, s0 / nu, s1 / nu, 1 / nu, u
        self.span = np.zeros(0, dtype=int)
        #: rows the ends alone fix: (k, lim, s0, s1), |s0 q0 + s1 qf| <= lim T^k
        self.fixed_rows: list[tuple[int, float, np.ndarray, np.ndarray]] = []
        kinds = [k for k in KINDS if np.isfinite(self.limits[k])]
        blocks = (self._append(k, _initial_pieces(self.n, self.f, k)) for k in kinds)
        A = np.vstack([np.zeros((0, self.nz + 1)), *blocks])
        cost = np.append(np.zeros(self.nz), 1.0)
        inf = np.full(self.nz + 1, np.inf)
        self.lp = LinearProgram(A, cost, -inf, inf, np.zeros(len(A)), backend)
        self.active: _Leg | None = None  # whose crank box the columns have

    def _append(self, kind: str, pieces: tuple[np.ndarray, ...]) -> np.ndarray:
        """The rows (2 r, nz + 1) of |M p| <= lim T^k, both signs, from the :func:`_pieces`
        of M; their meta is recorded.
        """
        a, nu, s0, s1, u, span, c0, c1 = pieces
        k, lim, r = KINDS.index(kind) + 1, self.limits[kind], len(nu)
        if len(c0):
            self.fixed_rows.append((k, lim, c0, c1))
        R = np.empty((2 * r, self.nz + 1))
        R[:r, :-1], R[r:, :-1] = a, -a
        w = -lim * self.t_ref**k / nu
        R[:r, -1], R[r:, -1] = w, w
        block = np.empty((7, 2 * r))
        block[0], block[1, :r], block[1, r:], block[2] = k, 1.0, -1.0, lim
        block[3, :r], block[3, r:], block[4, :r], block[4, r:] = (
            s0 / nu,
            -s0 / nu,
            s1 / nu,
            -s1 / nu,
        )
        block[5, :r], block[5, r:], block[6, :r], block[6, r:] = 1.0 / nu, 1.0 / nu, u, u
        self.meta = np.hstack([self.meta, block])
        self.span = np.concatenate([self.span, span, span])
        return R

    def upper(self, T: float, q0: float, qf: float) -> np.ndarray:
        """(rows,) u_r(T) of the leg that moves from ``q0`` to ``qf`` [rad]."""
        k, _, lim, s0, s1, inv, _ = self.meta
        return lim * inv * T**k - (s0 * q0 + s1 * qf)

    def sample_velocity(self, u: np.ndarray, spans: np.ndarray, leg: _Leg, T: float) -> int:
        """Add velocity rows at normalised times ``u`` (in ``spans``) not sampled yet; how
        many rows (their bounds those of ``leg`` at ``T``, reset at every solve).
        """
        known = self.meta[6][self.meta[0] == 1]
        if len(known):
            new = np.abs(u[:, None] - known[None, :]).min(axis=1) > 1e-12
            u, spans = u[new], spans[new]
        if not (len(u) and np.isfinite(self.limits["velocity"])):
            return 0
        M = _spline(self.n).basis_matrix(u, 1)
        rows = self._append("velocity", _pieces(M, self.f, u, spans))
        if len(rows):
            self.lp.add_rows(rows, self.upper(T, leg.q0, leg.qf)[-len(rows) :])
        return len(rows)


class _Leg:
    """One leg on its :class:`_Program`: its ends, its crank box, its solves."""

    def __init__(self, program: _Program, problem: Problem, leg: int) -> None:
        self.program, self.leg = program, leg
        self.n, self.f, self.nz = program.n, program.f, program.nz
        self.limits = program.limits
        self.q0, self.qf = float(problem.start_rad[leg]), float(problem.end_rad[leg])
        box = problem.alpha_limits_rad[leg]
        self.lo = np.append(np.full(self.nz, box[0]), -1.0)
        self.hi = np.append(np.full(self.nz, box[1]), np.inf)

    @property
    def lp(self) -> LinearProgram:
        return self.program.lp

    def floor(self) -> float:
        """The least T [s] the rows the ends alone fix allow: (|s0 q0 + s1 qf| / lim)^(1/k)."""
        return max(
            (
                float(np.max(np.abs(s0 * self.q0 + s1 * self.qf)) / lim) ** (1 / k)
                for k, lim, s0, s1 in self.program.fixed_rows
            ),
            default=0.0,
        )

    def solve(self, T: float) -> LPResult:
        """The LP at ``T``: g(T) is its cost, x its plan (:attr:`last` remembers it)."""
        if self.program.active is not self:
            self.lp.set_bounds(self.lo, self.hi)
            self.program.active = self
        self.lp.set_upper(self.program.upper(T, self.q0, self.qf))
        r = self.lp.solve()
        self.last = (T, r, len(self.lp.u))
        return r

    def fresh(self, T: float) -> LPResult | None:
        """This leg's last LP if it was solved at ``T`` with every row the LP has now."""
        last = getattr(self, "last", None)
        return last[1] if last and last[0] == T and last[2] == len(self.lp.u) else None

    def lowest(
        self, T: float, tmax: float, r: LPResult | None = None
    ) -> tuple[float, LPResult, str]:
        """Steps from below (module doc) from ``T`` (``r``: its LP, when solved) to the
        smallest time with g <= G_TOL: (T, its LP, ``optimal``), (a lower bound past tmax,
        LP, ``infeasible``) or ``failed``.
        """
        while True:
            r = self.solve(T) if r is None else r
            if not r.ok or self.lp.solves > MAX_LPS:
                return T, r, "failed"
            if r.cost <= G_TOL:
                return T, r, "optimal"
            Tn = self._step(r, T)
            if Tn > tmax * (1 + 1e-12):
                return Tn, r, "infeasible"
            if Tn <= T * (1 + 1e-15):  # g > 0 and no progress: the duals are not usable
                return T, r, "failed"
            T, r = Tn, None

    def _step(self, r: LPResult, T: float) -> float:
        """The root T' > T of L(T') = g(T) - sum_k a_k (T'^k - T^k), a_k = sum over the rows
        of power k of -y_r lim_r / nu_r >= 0: L is concave and decreasing, so Newton from
        the tangent's root (past the root, L <= 0 there) comes down to it monotonically.
        """
        k, _, lim, _, _, inv, _ = self.program.meta
        w = -r.row_dual.clip(max=0.0) * lim * inv
        a1, a2, a3 = (float(w[k == j].sum()) for j in (1, 2, 3))
        slope = a1 + 2 * a2 * T + 3 * a3 * T**2  # -L'(T)
        if not slope > 0:
            return T
        Tn = T + r.cost / slope
        for _ in range(30):
            L = r.cost - a1 * (Tn - T) - a2 * (Tn**2 - T**2) - a3 * (Tn**3 - T**3)
            step = L / (a1 + 2 * a2 * Tn + 3 * a3 * Tn**2)
            Tn += step  # L <= 0: a step down
            if -step <= 1e-15 * Tn:
                break
        return max(Tn, T)

    def control_points(self, x: np.ndarray) -> np.ndarray:
        """(n,) control points [rad] of the LP's x."""
        q0, qf = np.full(self.f, self.q0), np.full(self.f, self.qf)
        return np.concatenate([q0, x[: self.nz], qf])

    def cut(self, cp: np.ndarray, T: float, tol: float = CUT_TOL) -> int:
        """Add rows at the span vertices where the exact |alpha'| of ``cp`` exceeds the limit
        by more than ``tol`` (relative), and at :data:`CUT_OFFSETS` around each (the next
        plan's peak moves, but stays close); how many rows were added.
        """
        peak, u = velocity_peaks(self.n, cp)
        over = np.flatnonzero(peak / T > self.limits["velocity"] * (1 + tol))
        if not len(over):
            return 0
        b = _spline(self.n).breakpoints
        h = b[over + 1] - b[over]
        spans = np.concatenate([over] * (1 + len(CUT_OFFSETS)))
        uu = np.concatenate([u[over], *(u[over] + d * h for d in CUT_OFFSETS)])
        uu = np.clip(uu, b[spans], b[spans + 1])
        return self.program.sample_velocity(uu, spans, self, T)

    def ratio(self, cp: np.ndarray, T: float) -> float:
        """The factor T must grow by for ``cp`` to meet the leg's limits exactly: the largest
        of |v|/v_max, sqrt(|a|/a_max), cbrt(|j|/j_max) (exact maxima; 0 without limits).
        """
        at = _spline_rows(self.n)
        peaks = (
            velocity_peaks(self.n, cp)[0].max(),
            np.abs(at["acceleration"][0] @ cp).max(),
            np.abs(at["jerk"][0] @ cp).max(),
        )
        ratios = [
            float(q / (self.limits[kind] * T**k)) ** (1 / k)
            for k, (kind, q) in enumerate(zip(KINDS, peaks), start=1)
        ]
        return max(ratios)

    def binding(self, r: LPResult, T: float) -> list[Binding]:
        """The rows with a dual at the leg's T_i*, dT/dlim_r by the implicit function
        theorem on g(T, lim) = 0: -(y_r T^k / nu_r) / (sum_r y_r lim_r k T^(k-1) / nu_r).
        """
        k, sign, lim, _, _, inv, u = self.program.meta
        y = r.row_dual.clip(max=0.0)
        dg_dT = float(np.sum(y * lim * k * T ** (k - 1) * inv))
        if not dg_dT < 0:
            return []
        return [
            Binding(
                kind=KINDS[int(k[i]) - 1],
                leg=self.leg,
                side="hi" if sign[i] > 0 else "lo",
                u=float(u[i]),
                span=int(self.program.span[i]),
                dT_dlimit=float(-(y[i] * T ** k[i] * inv[i]) / dg_dT),
                dual=float(-y[i]),
            )
            for i in np.flatnonzero(y < -1e-12)
        ]


def _legs(problem: Problem, t_ref: float, backend: str | None) -> list[_Leg]:
    """The three legs, those with the same limits on one :class:`_Program`."""
    programs: dict[tuple[float, ...], _Program] = {}
    legs = []
    for i in range(3):
        key = tuple(float(problem.kinematic_limits(k)[i]) for k in KINDS)
        if key not in programs:
            programs[key] = _Program(problem, i, t_ref, backend)
        legs.append(_Leg(programs[key], problem, i))
    return legs


def _lower_bound(problem: Problem) -> float:
    """A time no plan beats [s]: rest to rest over d_i = |alpha_i(Tt) - alpha_i(0)| needs
    d/v, 2 sqrt(d/a) and (c d/j)^(1/3) (c = 32 with a = 0 ends, 12 without).
    """
    d = np.abs(problem.end_rad - problem.start_rad)
    c = 32.0 if problem.trajectory.fixed_ends == 3 else 12.0
    v, a, j = (problem.kinematic_limits(k) for k in KINDS)
    bounds = np.concatenate([d / v, 2.0 * np.sqrt(d / a), np.cbrt(c * d / j)])
    return float(bounds.max())


def _leg_time(leg: _Leg, T: float, tmax: float) -> tuple[float, LPResult, str, int]:
    """(T_leg, LP, status, cuts): the leg's own minimum time from ``T`` up, exact in its
    velocity maxima to CUT_TOL (cuts, module doc); ``fits`` when it fits at T as sampled
    (its plan there is checked with the others', :func:`_plans_at`).
    """
    cuts = 0
    T = max(T, leg.floor())
    r = leg.solve(T)
    if T > tmax * (1 + 1e-12):  # the rows the ends alone fix need more than tmax
        return T, r, "infeasible", 0
    if r.ok and r.cost < -G_TOL:
        return T, r, "fits", 0
    T, r, status = leg.lowest(T, tmax, r)
    for _ in range(MAX_CUT_ROUNDS):
        if status != "optimal" or not (added := leg.cut(leg.control_points(r.x), T)):
            break
        cuts += added
        T, r, status = leg.lowest(T, tmax)
    return T, r, status, cuts


def _plan_at(leg: _Leg, T: float, r: LPResult | None) -> tuple[np.ndarray, LPResult, int]:
    """(control points, LP, cuts): the leg's plan of least s at ``T`` (``r`` when it is
    already that LP), cut until its exact velocity maxima hold to CUT_TOL.
    """
    r = leg.solve(T) if r is None else r
    cuts = 0
    for _ in range(MAX_CUT_ROUNDS):
        if not (r.ok and (added := leg.cut(leg.control_points(r.x), T))):
            break
        cuts += added
        r = leg.solve(T)
    return leg.control_points(r.x), r, cuts


def _at_limit(legs: list[_Leg], T: float) -> tuple[np.ndarray | None, str, float]:
    """(plans, status, lower bound [s]) at the upper time limit ``T`` when the stretch would
    pass it: each leg cut until its exact maxima hold to 1e-9 (``optimal``), or its LP no
    longer fits at T (a proof, ``infeasible``, the bound one step past T), or neither within
    MAX_CUT_ROUNDS (``failed``).
    """
    cps = []
    for leg in legs:
        r = leg.solve(T)
        for _ in range(MAX_CUT_ROUNDS):
            if not r.ok:
                return None, "failed", T
            if r.cost > G_TOL:
                return None, "infeasible", leg._step(r, T)
            cp = leg.control_points(r.x)
            if leg.ratio(cp, T) <= 1.0 + 1e-9 or not leg.cut(cp, T, tol=0.0):
                break
            r = leg.solve(T)
        if leg.ratio(cp, T) > 1.0 + 1e-9:
            return None, "failed", T
        cps.append(cp)
    return np.array(cps), "optimal", T


def _legs_at(
    legs: list[_Leg], T: float, tmax: float, order: list[int], binding: dict[int, list[Binding]]
) -> tuple[float, str, int, dict[int, list[Binding]]]:
    """(T*, status, cuts, the binding rows of each leg that binds, from ``binding`` on): each
    leg in ``order`` steps T up from ``T`` when it does not fit there (module doc).
    """
    status, cuts = "optimal", 0
    for i in order:
        Ti, r, st, c = _leg_time(legs[i], T, tmax)
        cuts += c
        if st not in ("optimal", "fits"):
            return max(T, Ti), st, cuts, binding
        if st == "optimal":  # the leg binds at Ti: legs that bound a shorter T no longer do
            binding = dict(binding) if Ti <= T * (1 + 1e-12) else {}
            binding[i] = legs[i].binding(r, Ti)
        T = max(T, Ti)
    return T, status, cuts, binding


def plan_min_time(problem: Problem, backend: str | None = None) -> TimeOptimalPlan:
    """The minimum-time plan of an eligible ``problem`` (:func:`time_optimal_eligible`)
    under its kinematic limits, crank box and time limits (module doc); ``backend`` of the
    LPs (:data:`.linear_program.BACKENDS`, default ``highspy`` where installed).

    The legs are taken longest move first; a leg steps T up only when it does not fit at
    the largest T so far. Then every leg's plan at T is cut to exactness; a leg that no
    longer fits steps T up again (rare). Where the final stretch would pass tmax, the plans
    at tmax are cut further instead (:func:`_at_limit`). Where legs tie, each one's dT*/d(limit)
    is its own share: divided by the number of legs that bind (a subgradient, as IPOPT's
    multipliers split it), so that the rows of a limit common to them sum to its derivative.
    """
    tmin, tmax = problem.limits.time
    T = max(tmin, (1.0 - 1e-9) * _lower_bound(problem))
    legs = _legs(problem, max(T, 1e-3), backend)
    pending = [
        int(i) for i in np.argsort(-np.abs(problem.end_rad - problem.start_rad), kind="stable")
    ]
    status, cuts, cp = "optimal", 0, problem.initial_control_points_rad
    binding: dict[int, list[Binding]] = {}
    for _ in range(MAX_CUT_ROUNDS):  # a leg the cuts at T* made too slow steps T up again
        T, status, c, binding = _legs_at(legs, T, tmax, pending, binding)
        cuts += c
        if status != "optimal":
            break
        plans = [_plan_at(leg, T, leg.fresh(T)) for leg in legs]
        cuts += sum(c for _, _, c in plans)
        cp = np.array([p for p, _, _ in plans])
        pending = [i for i, (_, r, _) in enumerate(plans) if not (r.ok and r.cost <= G_TOL)]
        if not pending:
            break
    lower = T
    if status == "optimal":
        T *= max(1.0, *(leg.ratio(cp[i], T) for i, leg in enumerate(legs)))
        if T > tmax * (1 + 1e-12):
            at, status, bound = _at_limit(legs, tmax)
            T, lower = tmax, bound if status == "infeasible" else lower
            cp = at if at is not None else cp
    share = 1.0 / max(len(binding), 1)
    rows = [replace(b, dT_dlimit=b.dT_dlimit * share) for i in sorted(binding) for b in binding[i]]
    if status == "optimal" and not rows and lower <= tmin:
        rows = [Binding("time", -1, "lo", 0.0, -1, 1.0, 0.0)]
    return TimeOptimalPlan(
        control_points=cp,
        travel_time=float(T),
        lower_bound=float(lower),
        status=status,
        lps=sum({id(leg.lp): leg.lp.solves for leg in legs}.values()),
        cuts=cuts,
        backend=legs[0].lp.backend,
        binding=rows if status == "optimal" else [],
    )
