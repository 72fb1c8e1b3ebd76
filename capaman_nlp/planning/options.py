"""How to solve: one options record for every entry point (``solve``, studies, the CLI)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from .ga import GASettings
from .seeding import Progress

STARTS = ("initial", "ga", "multistart", "coarse")
SOLVERS = ("ipopt", "ga")
HESSIANS = ("limited-memory", "exact")


#: How a problem is transcribed (:class:`SolveOptions`).
TRANSCRIPTIONS = ("auto", "full", "kinematic", "linear")


@dataclass(frozen=True)
class SolveOptions:
    """Options of :func:`capaman_nlp.solve`, validated on construction.

    Attributes:
        start: IPOPT's initial guess: ``"initial"`` (the problem's initial trajectory),
            ``"ga"`` (the GA's best individual), ``"multistart"`` (IPOPT from the
            ``starts`` best distinct GA individuals, the best result kept) or ``"coarse"``
            (a single move solved first with :data:`~.solving.COARSE_POINTS` control points
            from its initial trajectory, refitted to n, IPOPT from there). Ignored when
            ``guess`` = (control points (3, n) [rad], Tt [s]) is given.
        solver: ``"ipopt"``, or ``"ga"`` for the GA alone (the paper's method).
        starts: number of multistart starts (>= 1).
        ga: GA settings (GAOT's defaults); rng_seed: the GA's seed (bit-for-bit repeatable).
        progress: per-generation callback of the GA (see :data:`~.seeding.Progress`).
        hessian: ``"limited-memory"`` (default: fastest here) or ``"exact"``.
        nodes_per_span: Gauss-Legendre nodes per knot span (default: the problem's).
        ipopt: extra IPOPT options, e.g. ``{"max_iter": 200}``.
        refine: how many times node bounds may be tightened after a fine-grid violation.
        transcription: ``"auto"``: linear programs for a minimum-time move
            (:mod:`~.time_optimal`, the NLP where a dynamic limit binds), else kinematic when
            K1 = 0 (:mod:`~capaman_nlp.transcription.kinematic`), else full; or ``"linear"``,
            ``"full"``, ``"kinematic"`` (IPOPT's NLP, either way).
    """

    start: str = "ga"
    solver: str = "ipopt"
    starts: int = 4
    ga: GASettings = field(default_factory=GASettings)
    rng_seed: int = 0
    progress: Progress | None = None
    guess: tuple[np.ndarray, float] | None = None
    hessian: str = "limited-memory"
    nodes_per_span: int | None = None
    ipopt: dict[str, Any] = field(default_factory=dict)
    refine: int = 3
    transcription: str = "auto"

    def __post_init__(self) -> None:
        for key, allowed in (
            ("start", STARTS),
            ("solver", SOLVERS),
            ("hessian", HESSIANS),
            ("transcription", TRANSCRIPTIONS),
        ):
            if getattr(self, key) not in allowed:
                raise ProblemError(key, getattr(self, key), f"must be one of {allowed}")
        for key, low in (("starts", 1), ("refine", 0), ("rng_seed", 0)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ProblemError(key, v, f"must be an integer >= {low}")
        nps = self.nodes_per_span
        if nps is not None and (
            isinstance(nps, bool) or not isinstance(nps, (int, np.integer)) or nps < 1
        ):
            raise ProblemError("nodes_per_span", nps, "must be an integer >= 1")
        if self.ga is None:
            object.__setattr__(self, "ga", GASettings())

    def replace(self, **changes: Any) -> SolveOptions:
        """A copy with some options changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def uses_ga(self) -> bool:
        """Whether the GA runs (alone or as IPOPT's seed)."""
        return self.guess is None and (
            self.solver == "ga" or self.start not in ("initial", "coarse")
        )
