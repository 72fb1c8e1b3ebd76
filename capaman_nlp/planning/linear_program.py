"""A small linear program solved again and again with new row bounds: HiGHS, kept hot.

    min c^T x   subject to   A x <= u,   lo <= x <= hi

:mod:`.time_optimal` solves one such LP for each trial travel time; only ``u`` changes
between them (and rows are added), so the dual simplex restarts from the last optimal
basis and a re-solve takes a few pivots. The backend is HiGHS through ``highspy`` where
it is installed; otherwise the same HiGHS through CasADi's ``conic`` plugin, solved
from scratch each time (correct, slower).

Duals follow one convention whatever the backend: ``row_dual[r]`` = d(optimal cost) /
d u_r, so it is <= 0 on a binding row of a minimisation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["LPResult", "LinearProgram", "BACKENDS"]

#: The backends, in the order they are tried.
BACKENDS = ("highspy", "casadi")
#: Primal and dual feasibility tolerances of HiGHS (its defaults are 1e-7).
TOLERANCE = 1e-10


@dataclass(frozen=True)
class LPResult:
    """One solve: ``ok`` (an optimal basis), the primal ``x``, ``row_dual`` (d cost / d u,
    <= 0 where a row binds), the optimal ``cost``, and the simplex pivots it took.
    """

    ok: bool
    x: np.ndarray
    row_dual: np.ndarray
    cost: float
    pivots: int


def _pass_rows(h: Any, A: np.ndarray, u: np.ndarray) -> None:
    """Append the rows ``A`` (r, k) x <= ``u`` (r,) to the HiGHS model ``h`` (its nonzeros
    row by row).
    """
    if not len(u):
        return
    r, c = np.nonzero(A)
    starts = np.searchsorted(r, np.arange(len(u))).astype(np.int32)
    h.addRows(len(u), np.full(len(u), -np.inf), u, len(r), starts, c.astype(np.int32), A[r, c])


def _highspy() -> Any:
    """The ``highspy`` module, or None where it is not installed."""
    try:
        import highspy
    except ImportError:
        return None
    return highspy


class LinearProgram:
    """The LP of the module doc, with ``A`` (m, k) dense, cost ``c`` (k,), column bounds
    ``lo``, ``hi`` (k,) and row upper bounds ``u`` (m,); ``backend`` one of :data:`BACKENDS`
    (default: ``highspy`` where installed).
    """

    def __init__(
        self,
        A: np.ndarray,
        c: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        u: np.ndarray,
        backend: str | None = None,
    ) -> None:
        hs = _highspy()
        self.backend = backend or ("highspy" if hs is not None else "casadi")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend = {self.backend!r}: must be one of {BACKENDS}")
        if self.backend == "highspy" and hs is None:
            raise ValueError("backend = 'highspy': the highspy package is not installed")
        self.A, self.c = np.array(A, dtype=float), np.array(c, dtype=float)
        self.lo, self.hi, self.u = (np.array(v, dtype=float) for v in (lo, hi, u))
        self.solves = 0
        self._rows = self._every_row(len(self.u))
        self._h: Any = self._highs(hs) if self.backend == "highspy" else None
        self._optimal = hs.HighsModelStatus.kOptimal if self._h is not None else None
        self._conic: Any = None

    @staticmethod
    def _every_row(m: int) -> tuple[np.ndarray, np.ndarray]:
        """(indices (m,) int32, lower bounds (m,) all -inf) of every row, for HiGHS."""
        return np.arange(m, dtype=np.int32), np.full(m, -np.inf)

    # ------------------------------------------------------------------ highspy
    def _highs(self, hs: Any) -> Any:
        h = hs.Highs()
        for name, value in (
            ("output_flag", False),
            ("primal_feasibility_tolerance", TOLERANCE),
            ("dual_feasibility_tolerance", TOLERANCE),
            ("presolve", "off"),  # re-solves start from the last basis, not a presolved model
        ):
            h.setOptionValue(name, value)
        # the columns, then the rows, through the calls that take numpy arrays as they are (a
        # HighsLp's fields copy a sequence element by element: 0.4 ms against 0.13 ms)
        k = len(self.c)
        h.addVars(k, self.lo, self.hi)
        h.changeColsCost(k, np.arange(k, dtype=np.int32), self.c)
        _pass_rows(h, self.A, self.u)
        return h

    # ------------------------------------------------------------------ both
    def set_upper(self, u: np.ndarray) -> None:
        """New row upper bounds (m,)."""
        self.u = np.array(u, dtype=float)
        if self._h is not None:
            self._h.changeRowsBounds(len(self.u), *self._rows, self.u)

    def set_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """New column bounds (k,) each."""
        self.lo, self.hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
        if self._h is not None:
            k = len(self.lo)
            self._h.changeColsBounds(k, np.arange(k, dtype=np.int32), self.lo, self.hi)

    def set_cost(self, c: np.ndarray) -> None:
        """A new cost vector (k,)."""
        self.c = np.array(c, dtype=float)
        if self._h is not None:
            k = len(self.c)
            self._h.changeColsCost(k, np.arange(k, dtype=np.int32), self.c)

    def add_rows(self, A: np.ndarray, u: np.ndarray) -> None:
        """Append rows ``A`` (r, k) x <= ``u`` (r,)."""
        A, u = np.atleast_2d(np.asarray(A, dtype=float)), np.asarray(u, dtype=float)
        self.A, self.u = np.vstack([self.A, A]), np.concatenate([self.u, u])
        self._rows = self._every_row(len(self.u))
        self._conic = None
        if self._h is not None:
            _pass_rows(self._h, A, u)

    def solve(self) -> LPResult:
        """Solve with the current bounds (hot from the last basis with ``highspy``)."""
        self.solves += 1
        return self._solve_highspy() if self._h is not None else self._solve_casadi()

    def _solve_highspy(self) -> LPResult:
        h = self._h
        h.run()
        sol = h.getSolution()
        return LPResult(  # single values, not getInfo(): it copies the whole record
            ok=bool(h.getModelStatus() == self._optimal),
            x=np.array(sol.col_value, dtype=float),
            row_dual=np.array(sol.row_dual, dtype=float),
            cost=float(h.getObjectiveValue()),
            pivots=int(h.getInfoValue("simplex_iteration_count")[1]),
        )

    def _solve_casadi(self) -> LPResult:
        import casadi as ca

        if self._conic is None:
            opts: dict[str, Any] = {
                "error_on_fail": False,
                "highs": {
                    "output_flag": False,
                    "primal_feasibility_tolerance": TOLERANCE,
                    "dual_feasibility_tolerance": TOLERANCE,
                },
            }
            self._dm = ca.sparsify(ca.DM(self.A))
            self._conic = ca.conic("lp", "highs", {"a": self._dm.sparsity()}, opts)
        r = self._conic(g=self.c, a=self._dm, lba=-np.inf, uba=self.u, lbx=self.lo, ubx=self.hi)
        stats = self._conic.stats()
        return LPResult(
            ok=bool(stats.get("success", False)),
            x=np.array(r["x"], dtype=float).ravel(),
            row_dual=-np.array(r["lam_a"], dtype=float).ravel(),  # CasADi: d cost/d u = -lam_a
            cost=float(r["cost"]),
            pivots=int(stats.get("simplex_iteration_count", 0)),
        )
