"""The linear programs of :mod:`.time_optimal`: one HiGHS model per set of legs that share
their limits, and each leg's solves on it.

A leg's LP at a trial time T has columns z (its free control points) and s, and rows
(a_r z - lim_r T_ref^k s) / nu_r <= u_r(T) = (lim_r T^k - c_r) / nu_r from
:mod:`.limit_rows`: its cost g(T) = min s is the least relative excess a plan of the leg must
accept at T. The legs with the same limits have the same rows (only c_r, the share of their
fixed end control points, and their crank boxes differ), so they share one model
(:class:`Program`) and each solve starts from the basis of the last. A :class:`Leg` steps T
up from below on the duals (:meth:`Leg.lowest`), cuts rows at its exact velocity maxima
(:meth:`Leg.cut`), stretches T to them (:meth:`Leg.ratio`) and reports its binding rows
(:meth:`Leg.binding`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem import Problem
from .limit_rows import KINDS, cubic, initial_pieces, pieces, spline_rows, velocity_peaks
from .linear_program import LinearProgram, LPResult

__all__ = ["Binding", "CUT_TOL", "G_TOL", "Leg", "Program", "legs_of"]

G_TOL = 1e-11  # relative excess at which g(T) counts as 0
#: Relative excess of an exact span maximum of |alpha'| that adds a cut; it also bounds
#: the final stretch of T: T <= T_lower (1 + CUT_TOL).
CUT_TOL = 1e-5
MAX_LPS = 150  # per program (the legs that share their limits)
#: Where a cut adds rows beside the vertex, as shares of its span.
CUT_OFFSETS = (-1 / 4, -1 / 16, -1 / 64, 1 / 64, 1 / 16, 1 / 4)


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


class Program:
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
        blocks = (self._append(k, initial_pieces(self.n, self.f, k)) for k in kinds)
        A = np.vstack([np.zeros((0, self.nz + 1)), *blocks])
        cost = np.append(np.zeros(self.nz), 1.0)
        inf = np.full(self.nz + 1, np.inf)
        self.lp = LinearProgram(A, cost, -inf, inf, np.zeros(len(A)), backend)
        self.active: Leg | None = None  # whose crank box the columns have

    def _append(self, kind: str, shared: tuple[np.ndarray, ...]) -> np.ndarray:
        """The rows (2 r, nz + 1) of |M p| <= lim T^k, both signs, from ``shared``, the
        :func:`.limit_rows.pieces` of M; their meta is recorded.
        """
        a, nu, s0, s1, u, span, c0, c1 = shared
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

    def sample_velocity(self, u: np.ndarray, spans: np.ndarray, leg: Leg, T: float) -> int:
        """Add velocity rows at normalised times ``u`` (in ``spans``) not sampled yet; how
        many rows (their bounds those of ``leg`` at ``T``, reset at every solve).
        """
        known = self.meta[6][self.meta[0] == 1]
        if len(known):
            new = np.abs(u[:, None] - known[None, :]).min(axis=1) > 1e-12
            u, spans = u[new], spans[new]
        if not (len(u) and np.isfinite(self.limits["velocity"])):
            return 0
        M = cubic(self.n).basis_matrix(u, 1)
        rows = self._append("velocity", pieces(M, self.f, u, spans))
        if len(rows):
            self.lp.add_rows(rows, self.upper(T, leg.q0, leg.qf)[-len(rows) :])
        return len(rows)


class Leg:
    """One leg on its :class:`Program`: its ends, its crank box, its solves."""

    def __init__(self, program: Program, problem: Problem, leg: int) -> None:
        self.program, self.leg = program, leg
        self.n, self.f, self.nz = program.n, program.f, program.nz
        self.limits = program.limits
        self.q0, self.qf = float(problem.start_rad[leg]), float(problem.end_rad[leg])
        self.last: tuple[float, LPResult, int] | None = None  # (T, LP, rows) of the last solve
        #: (cp, peaks, where) of the last :meth:`peaks`: a plan is cut, then stretched
        self._peaks: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        box = problem.alpha_limits_rad[leg]
        self.lo = np.append(np.full(self.nz, box[0]), -1.0)
        self.hi = np.append(np.full(self.nz, box[1]), np.inf)

    @property
    def lp(self) -> LinearProgram:
        """The LP of this leg's :class:`Program` (shared with the legs of its limits)."""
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
        last = self.last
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

    def peaks(self, cp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:func:`.limit_rows.velocity_peaks` of ``cp`` (n,), computed once for the same
        control points (a leg's plan is cut, then its time stretched, on the same maxima).
        """
        last = self._peaks
        if last is None or not np.array_equal(last[0], cp):
            last = self._peaks = (np.array(cp, dtype=float), *velocity_peaks(self.n, cp))
        return last[1], last[2]

    def cut(self, cp: np.ndarray, T: float, tol: float | None = None) -> int:
        """Add rows at the span vertices where the exact |alpha'| of ``cp`` exceeds the limit
        by more than ``tol`` (relative; default :data:`CUT_TOL`), and at :data:`CUT_OFFSETS`
        around each (the next plan's peak moves, but stays close); how many rows were added.
        """
        tol = CUT_TOL if tol is None else tol
        peak, u = self.peaks(cp)
        over = np.flatnonzero(peak / T > self.limits["velocity"] * (1 + tol))
        if not len(over):
            return 0
        b = cubic(self.n).breakpoints
        h = b[over + 1] - b[over]
        spans = np.concatenate([over] * (1 + len(CUT_OFFSETS)))
        uu = np.concatenate([u[over], *(u[over] + d * h for d in CUT_OFFSETS)])
        uu = np.clip(uu, b[spans], b[spans + 1])
        return self.program.sample_velocity(uu, spans, self, T)

    def ratio(self, cp: np.ndarray, T: float) -> float:
        """The factor T must grow by for ``cp`` to meet the leg's limits exactly: the largest
        of |v|/v_max, sqrt(|a|/a_max), cbrt(|j|/j_max) (exact maxima; 0 without limits).
        """
        at = spline_rows(self.n)
        peaks = (
            self.peaks(cp)[0].max(),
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


def legs_of(problem: Problem, t_ref: float, backend: str | None) -> list[Leg]:
    """The three legs, those with the same limits on one :class:`Program`."""
    programs: dict[tuple[float, ...], Program] = {}
    legs = []
    for i in range(3):
        key = tuple(float(problem.kinematic_limits(k)[i]) for k in KINDS)
        if key not in programs:
            programs[key] = Program(problem, i, t_ref, backend)
        legs.append(Leg(programs[key], problem, i))
    return legs
