"""Ways to produce IPOPT's initial guess: the GA (the paper's method) and multistart.

:class:`CapamanGA` presents a built NLP to the generic GA of :mod:`capaman_nlp.planning.ga` on the
NLP's own design variables z = (free control points [rad], Tt [s]) within the NLP's
bounds. Its objective is the NLP's f (same quadrature, same E0 and J0), evaluated for a
whole batch of individuals in one call of the NLP's ``terms`` CasADi function (mapped
over the columns); its violation is the summed excess of the scaled torque, stroke and
reachability constraints at the nodes, so "feasible" means what it means to IPOPT.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from ..problem import Problem
from ..transcription import NLP
from .ga import GARun, GASettings, GeneticAlgorithm

#: ``progress(generation, best f, feasible share, elapsed s)``, called once per generation.
Progress = Callable[[int, float, float, float], None]


class CapamanGA:
    """The CaPaMan planning problem as a :class:`~capaman_nlp.ga.BatchProblem`."""

    def __init__(self, nlp: NLP, problem: Problem | None = None) -> None:
        self.nlp = nlp
        problem = nlp.problem if problem is None else problem
        self.problem = problem
        p, lbx, ubx, lbg, ubg, x0 = nlp.with_problem(problem)
        self.p = p
        b, g = nlp.blocks, nlp.groups
        va_lo, va_hi = junction_bounds(nlp, problem)
        self.lower = np.concatenate([lbx[b.slice("cp")], va_lo, lbx[b.slice("Tt")]])
        self.upper = np.concatenate([ubx[b.slice("cp")], va_hi, ubx[b.slice("Tt")]])
        rows = slice(g.slice("torque").start, g.size)  # the "path" rows of terms: torque to the end
        self.lbg, self.ubg = lbg[rows], ubg[rows]
        _, _, _, _, E0, J0 = (float(v) for v in nlp.funcs["metrics"](x0, p))
        self.E0, self.J0 = E0, J0
        self.K = np.array(problem.objective.weights)
        self.T0 = problem.trajectory.initial_time + problem.dwell_time
        self.z0 = nlp.to_z(*nlp.initial_plan(problem))
        self.threads = max(1, min(2, os.cpu_count() or 1))
        self._maps: dict[int, ca.Function] = {}

    def _batch(self, k: int) -> ca.Function:
        """The NLP's ``terms`` mapped over k individuals on the machine's cores (cached)."""
        if k not in self._maps:
            terms = self.nlp.funcs["terms"]
            self._maps[k] = (
                terms.map(k, "thread", self.threads) if self.threads > 1 and k > 1 else terms.map(k)
            )
        return self._maps[k]

    def to_guess(self, z: np.ndarray) -> tuple[np.ndarray, Any]:
        """The plan (full control points [rad], Tt or segment times [s]) of an individual."""
        return self.nlp.plan_of(self.nlp.pack_z(z, self.p), self.p)

    def evaluate(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, nz) -> f (k,), violation (k,): one batched call of the NLP's graph."""
        E, Tt, J, path = (np.array(v) for v in self._batch(len(Z))(np.asarray(Z).T, self.p))
        f = self.K[0] * E / self.E0 + self.K[1] * Tt / self.T0 + self.K[2] * J / self.J0
        lo, hi = self.lbg[:, None], self.ubg[:, None]
        with np.errstate(invalid="ignore"):
            excess = np.where(np.isfinite(lo), np.maximum(lo - path, 0), 0) + np.where(
                np.isfinite(hi), np.maximum(path - hi, 0), 0
            )
        viol = excess.sum(axis=0)
        viol[~np.isfinite(path).all(axis=0)] = np.inf  # a node pose does not exist
        return f.ravel(), viol.ravel()


def junction_bounds(nlp: NLP, problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """GA bounds of the junction states (row-major (3, 2F): v [rad/s], a [rad/s^2] per
    junction): the kinematic limits where given, else 4x the fastest straight crank rate
    of the initial task and 4x that over its shortest segment time.
    """
    if "va" not in nlp.blocks.entries:
        return np.zeros(0), np.zeros(0)
    F = nlp.blocks.entries["va"][1][1] // 2
    pts, T0s = problem.task_points, problem.initial_segment_times
    rate = 4.0 * max(
        float(np.max(np.abs(b.alpha - a.alpha))) / T for a, b, T in zip(pts[:-1], pts[1:], T0s)
    )
    v = np.where(
        np.isfinite(problem.kinematic_limits("velocity")),
        problem.kinematic_limits("velocity"),
        rate,
    )
    a = np.where(
        np.isfinite(problem.kinematic_limits("acceleration")),
        problem.kinematic_limits("acceleration"),
        rate / float(np.min(T0s)),
    )
    hi = np.stack([np.tile([vi, ai], F) for vi, ai in zip(v, a)]).ravel()
    return -hi, hi


def run_ga(
    nlp: NLP,
    problem: Problem,
    settings: GASettings | None = None,
    seed: int = 0,
    progress: Progress | None = None,
) -> tuple[CapamanGA, GARun]:
    """Run the GA on ``problem`` (with the NLP's structure); the initial trajectory is one
    member of the first population. Bit-for-bit repeatable for a given ``seed``.
    """
    adapter = CapamanGA(nlp, problem)
    rng = np.random.default_rng(seed)
    result = GeneticAlgorithm(settings).run(
        adapter, rng, initial=adapter.z0[None, :], progress=progress
    )
    return adapter, result


def distinct_starts(
    adapter: CapamanGA, result: GARun, count: int, tol: float = 1e-3
) -> list[np.ndarray]:
    """Up to ``count`` individuals of the final population, best first, each at least
    ``tol`` (in bound-normalised units, infinity norm) from those already taken.
    """
    span = np.where(adapter.upper > adapter.lower, adapter.upper - adapter.lower, 1.0)
    picked: list[np.ndarray] = []
    for z, v in zip(result.population, result.pop_violation):
        if not np.isfinite(v):
            continue
        if all(np.max(np.abs((z - q) / span)) > tol for q in picked):
            picked.append(z)
        if len(picked) == count:
            break
    return picked
