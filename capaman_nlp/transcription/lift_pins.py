"""Lifted variables that a problem leaves free, pinned so that IPOPT's barrier is bounded.

The NLP lifts its two non-smooth terms (module :mod:`.nlp`):

- the jerk epigraph J >= +-jerk_k / J0 (rows ``jerk``), with cost K3 J;
- the power split pp_i - pm_i = p_i T0 / E0, pp, pm >= 0 (rows ``power``), with cost
  K1 (c+_i pp_i + c-_i pm_i).

When K3 = 0 (and no epsilon bound holds J), nothing bounds J from above; when
K1 (c+_i + c-_i) = 0 (energy not weighted, or an ideal regenerating drive, eta = 1), the
direction pp_i = pm_i + s costs nothing. Along such a ray the log-barrier decreases without
bound, so IPOPT drifts: J reached 1e5 at K3 = 0 in the weight sweep, at 3-7x the
iterations of a neighbouring point, and eta = 1 needed the exact-Hessian fallback.

Pinning changes none of the problem's optima (IPOPT's path changes, though, so on this
non-convex problem it may end at another local optimum: prototype, simplified model, at
weights (0.5, 0.5, 0) 0.70950 against 0.70878 unpinned, at (0.7, 0.3, 0) 0.82152 against 0.82259):

- K3 = 0: J fixed at 0, the ``jerk`` rows free (-inf, inf): J enters nothing else;
- K1 (c+_i + c-_i) = 0: pm_i fixed at 0 and pp_i free in sign, so pp_i = p_i T0 / E0; its
  cost K1 c+_i pp_i equals K1 (c+_i pp_i + c-_i pm_i) of every split, as c-_i = -c+_i or K1 = 0.

Fixed variables leave IPOPT's problem (``fixed_variable_treatment``: make_parameter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem import Problem
from .layout import Layout
from .parameters import energy_coefficients


@dataclass(frozen=True)
class LiftPins:
    """Which lifted variables ``problem`` leaves free: J, and the split of each leg (3,)."""

    jerk: bool
    split: tuple[bool, bool, bool]

    @classmethod
    def of(cls, problem: Problem, jerk_bounded: bool = False) -> LiftPins:
        """The pins of ``problem``; ``jerk_bounded``: an epsilon bound holds J (keep it)."""
        K = problem.objective.weights
        c = energy_coefficients(problem)
        free = K[0] * (c[:, 0] + c[:, 1]) == 0.0
        return cls(
            jerk=K[2] == 0.0 and not jerk_bounded,
            split=tuple(bool(v) for v in free),  # type: ignore[arg-type]
        )

    def apply(
        self,
        blocks: Layout,
        groups: Layout,
        lbx: np.ndarray,
        ubx: np.ndarray,
        lbg: np.ndarray,
        ubg: np.ndarray,
    ) -> None:
        """Pin, in place, the bounds (lbx, ubx, lbg, ubg) of an NLP
        with ``blocks`` and ``groups``.
        """
        if self.jerk:
            lbx[blocks.slice("J")] = ubx[blocks.slice("J")] = 0.0
            lbg[groups.slice("jerk")], ubg[groups.slice("jerk")] = -np.inf, np.inf
        for leg in (k for k in range(3) if self.split[k]):
            pp, pm = _leg(blocks, "pp", leg), _leg(blocks, "pm", leg)
            lbx[pp], ubx[pp] = -np.inf, np.inf
            lbx[pm] = ubx[pm] = 0.0

    def freed_rows(self, groups: Layout) -> np.ndarray:
        """Boolean mask of the rows of g these pins free (the ``jerk`` rows when J is pinned):
        they leave IPOPT's problem (kept with (-inf, inf) bounds they cost 44 iterations
        against 30 at weights (0.5, 0.5, 0)).
        """
        mask = np.zeros(groups.size, dtype=bool)
        if self.jerk:
            mask[groups.slice("jerk")] = True
        return mask

    def settle(
        self, blocks: Layout, x: np.ndarray, jerk: float, lam_x: np.ndarray | None = None
    ) -> None:
        """Make a start ``x`` (and its bound multipliers ``lam_x``) fit these pins, in place,
        keeping pp - pm: a warm start may come from a point pinned otherwise. ``jerk`` is
        max |jerk_k| / J0 of the plan in x, the value of an unpinned J (if it is below).
        """
        J = blocks.slice("J")
        if self.jerk:
            x[J] = 0.0
        else:
            x[J] = max(float(x[J][0]), jerk)
        for leg in range(3):
            pp, pm = _leg(blocks, "pp", leg), _leg(blocks, "pm", leg)
            d = x[pp] - x[pm]
            if self.split[leg]:
                x[pp], x[pm] = d, 0.0
            elif np.any(x[pp] < 0.0) or np.any(x[pm] < 0.0):
                x[pp], x[pm] = np.maximum(d, 0.0), np.maximum(-d, 0.0)
            if lam_x is not None and self.split[leg]:
                lam_x[pp] = 0.0  # pp has no bound now
        if lam_x is not None and self.jerk:
            lam_x[J] = 0.0


def _leg(blocks: Layout, name: str, leg: int) -> slice:
    """Entries of leg ``leg`` (0-based) in the (3, M) row-major block ``name``."""
    start, (_, cols) = blocks.entries[name]
    return slice(start + leg * cols, start + (leg + 1) * cols)
