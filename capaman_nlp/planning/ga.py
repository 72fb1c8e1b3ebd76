"""A real-coded genetic algorithm in the manner of GAOT (Houck, Joines and Kay, 1995).

Generic: it minimises any :class:`BatchProblem` (box bounds plus a batch evaluation
returning the objective and a constraint violation per individual); the CaPaMan
adapter lives in :mod:`capaman_nlp.seeding`.

Per generation (GAOT's ``ga.m``): normalised geometric ranking selection of a new
population, then crossovers (``arith``, ``heuristic``, ``simple``) and mutations
(``boundary``, ``multi_non_uniform``, ``non_uniform``, ``uniform``), each applied a set
number of times to randomly chosen individuals, and elitism (the best so far replaces
the worst). Unlike GAOT, all children of a generation are evaluated in one batch, so
each operator draws distinct individuals that were evaluated in the previous step.

Constraints: individuals are ranked feasibility first (Deb's rules): every feasible one
before every infeasible one; feasible ones by f, infeasible ones by their violation.

Ranking selection (GAOT ``normGeomSelect``): the individual of rank r (1 = best) of P is
drawn with probability q' (1 - q)^(r - 1), q' = q / (1 - (1 - q)^P).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Protocol

import numpy as np

from ..exceptions import ProblemError
from ..interrupts import raise_pending

CROSSOVERS = ("arith", "heuristic", "simple")
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")
MUTATIONS = ("boundary", "multi_non_uniform", "non_uniform", "uniform")


class BatchProblem(Protocol):
    """What the GA needs: bounds and a batch evaluation."""

    lower: np.ndarray  # (nz,)
    upper: np.ndarray  # (nz,)

    def evaluate(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, nz) individuals -> f (k,), violation (k,) >= 0 (0 = feasible)."""


@dataclass(frozen=True)
class GASettings:
    """GAOT's defaults: population 80, 100 generations, q = 0.08, crossovers
    arith/heuristic/simple twice each (heuristic: 3 retries), mutations boundary 4,
    multi-non-uniform 6, non-uniform 4, uniform 4 (b = 3), elitism.
    """

    population: int = 80
    generations: int = 100
    selection_q: float = 0.08
    arith: int = 2
    heuristic: int = 2
    simple: int = 2
    heuristic_retries: int = 3
    boundary: int = 4
    multi_non_uniform: int = 6
    non_uniform: int = 4
    uniform: int = 4
    non_uniform_b: float = 3.0
    elitism: bool = True

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("int", int) and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise ProblemError(f"ga.{f.name}", v, "must be an integer >= 0")
        if self.population < 2:
            raise ProblemError("ga.population", self.population, "must be >= 2")
        if self.generations < 1:
            raise ProblemError("ga.generations", self.generations, "must be >= 1")
        if (
            self.arith + self.heuristic + self.simple + sum(getattr(self, m) for m in MUTATIONS)
            == 0
        ):
            raise ProblemError(
                "ga.arith",
                self.arith,
                "every crossover and mutation count is 0: the GA would never change an individual",
            )
        if not 0.0 < self.selection_q < 1.0:
            raise ProblemError("ga.selection_q", self.selection_q, "must be in (0, 1)")
        if self.non_uniform_b <= 0:
            raise ProblemError("ga.non_uniform_b", self.non_uniform_b, "must be > 0")
        changed = 2 * (self.arith + self.heuristic + self.simple) + sum(
            getattr(self, m) for m in MUTATIONS
        )
        if changed > self.population:
            raise ProblemError(
                "ga.population",
                self.population,
                f"must be >= the {changed} individuals the operators change per generation",
            )

    @classmethod
    def from_strings(cls, items: list[str], **base: Any) -> GASettings:
        """Settings from ``KEY=VALUE`` strings (the CLI's ``--ga-option``)."""
        kinds = {f.name: f.type for f in fields(cls)}
        kw = dict(base)
        for item in items:
            key, sep, raw = item.partition("=")
            if not sep or key not in kinds:
                raise ProblemError(
                    f"ga.{key}",
                    raw if sep else item,
                    f"unknown GA setting (known: {', '.join(kinds)})",
                )
            kind = kinds[key]
            if kind in ("bool", bool):
                word = raw.strip().lower()
                if word not in _TRUE + _FALSE:
                    raise ProblemError(
                        f"ga.{key}", raw, "must be true or false (yes/no, on/off, 1/0)"
                    )
                kw[key] = word in _TRUE
                continue
            try:
                kw[key] = float(raw) if kind in ("float", float) else int(raw)
            except ValueError:
                what = "a number" if kind in ("float", float) else "an integer"
                raise ProblemError(f"ga.{key}", raw, f"must be {what}") from None
        return cls(**kw)


@dataclass
class GARun:
    """Best individual, final population (ranked) and the history of the run."""

    best: np.ndarray  # (nz,)
    f: float
    violation: float
    population: np.ndarray  # (P, nz), best first
    pop_f: np.ndarray
    pop_violation: np.ndarray
    history: dict[str, list[float]] = field(default_factory=dict)
    evaluations: int = 0
    time_s: float = 0.0
    eval_time_s: float = 0.0

    @property
    def feasible(self) -> bool:
        """The best individual violates no constraint."""
        return self.violation <= 0.0

    def summary(self) -> dict[str, Any]:
        """Plain data of the run, without the final population."""
        d = {
            k: v
            for k, v in asdict(self).items()
            if k not in ("population", "pop_f", "pop_violation")
        }
        d["best"] = self.best.tolist()
        d["feasible"] = self.feasible
        return d


def rank_order(f: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """Indices best first: feasible by f, then infeasible by violation (NaN f is worst)."""
    feasible = violation <= 0.0
    key_f = np.where(np.isfinite(f), f, np.inf)
    return np.lexsort((key_f, np.where(feasible, 0.0, violation), ~feasible))


class _Evaluator:
    """``problem.evaluate`` counting individuals and time; an individual whose f or
    violation is not finite is infeasible (violation inf).
    """

    def __init__(self, problem: BatchProblem) -> None:
        self.problem, self.count, self.seconds = problem, 0, 0.0

    def __call__(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = time.perf_counter()
        f, v = self.problem.evaluate(Z)
        self.seconds += time.perf_counter() - t
        self.count += len(Z)
        f, v = np.asarray(f, float), np.asarray(v, float)
        return f, np.where(np.isfinite(v) & np.isfinite(f), v, np.inf)


def _record(
    hist: dict[str, list[float]], best_f: float, best_v: float, f: np.ndarray, feas: np.ndarray
) -> None:
    """Append a generation to the history: best f and violation, mean feasible f, share."""
    hist["best_f"].append(float(best_f))
    hist["mean_f"].append(float(np.mean(f[feas])) if feas.any() else float("nan"))
    hist["feasible_share"].append(float(feas.mean()))
    hist["best_violation"].append(float(best_v))


class GeneticAlgorithm:
    """Run the GA of the module doc; ``progress(gen, best_f, feasible_share, elapsed)``
    is called once per generation when given.
    """

    def __init__(self, settings: GASettings | None = None) -> None:
        self.settings = settings or GASettings()

    def run(
        self,
        problem: BatchProblem,
        rng: np.random.Generator,
        initial: np.ndarray | None = None,
        progress: Callable[[int, float, float, float], None] | None = None,
    ) -> GARun:
        """Minimise ``problem``; ``initial`` (k, nz) individuals are put in the first
        population (the rest uniform in the bounds). Each generation, in the order of
        GAOT's ``ga.m``: normalised geometric ranking selection, the operators on distinct
        individuals (:meth:`_operate`), their batch evaluation, elitism, the history.
        """
        s = self.settings
        lo, hi = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
        P, nz = s.population, len(lo)
        t_start = time.perf_counter()
        evaluate = _Evaluator(problem)
        pop = lo + rng.random((P, nz)) * (hi - lo)
        if initial is not None:
            k = min(len(initial), P)
            pop[:k] = np.clip(np.asarray(initial, float)[:k], lo, hi)
        f, v = evaluate(pop)
        hist: dict[str, list[float]] = {
            "best_f": [],
            "mean_f": [],
            "feasible_share": [],
            "best_violation": [],
        }
        cum = self._selection_cdf(P)
        order = rank_order(f, v)
        best = (pop[order[0]].copy(), f[order[0]], v[order[0]])
        for gen in range(1, s.generations + 1):
            pick = rank_order(f, v)[np.searchsorted(cum, rng.random(P))]
            pop, f, v = pop[pick].copy(), f[pick].copy(), v[pick].copy()
            changed = self._operate(pop, f, v, lo, hi, gen, rng)
            f[changed], v[changed] = evaluate(pop[changed])
            order = self._keep_elite(pop, f, v, best)
            best = (pop[order[0]].copy(), f[order[0]], v[order[0]])
            feas = v <= 0
            _record(hist, best[1], best[2], f, feas)
            if progress is not None:
                progress(gen, float(best[1]), float(feas.mean()), time.perf_counter() - t_start)
            raise_pending()  # a Ctrl-C that a threaded CasADi call swallowed
        order = rank_order(f, v)
        return GARun(
            best=best[0],
            f=float(best[1]),
            violation=float(best[2]),
            population=pop[order],
            pop_f=f[order],
            pop_violation=v[order],
            history=hist,
            evaluations=evaluate.count,
            time_s=time.perf_counter() - t_start,
            eval_time_s=evaluate.seconds,
        )

    def _selection_cdf(self, P: int) -> np.ndarray:
        """(P,) cumulative probabilities of normalised geometric ranking: rank r is picked
        with q' (1 - q)^r, q' = q / (1 - (1 - q)^P).
        """
        q = self.settings.selection_q
        cum = np.cumsum(q / (1.0 - (1.0 - q) ** P) * (1.0 - q) ** np.arange(P))
        cum[-1] = 1.0 + 1e-12
        return cum

    def _operate(
        self,
        pop: np.ndarray,
        f: np.ndarray,
        v: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        gen: int,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """Apply every crossover and mutation of the settings, each to distinct, evaluated
        individuals of ``pop`` (in place); the indices changed.
        """
        s = self.settings
        n_x = s.arith + s.heuristic + s.simple
        n_m = sum(getattr(s, m) for m in MUTATIONS)
        idx = rng.permutation(len(pop))[: 2 * n_x + n_m]
        changed: list[int] = []
        k = 0
        for op in CROSSOVERS:
            for _ in range(getattr(s, op)):
                a, b = idx[k], idx[k + 1]
                k += 2
                pop[a], pop[b] = self._crossover(op, pop[a], pop[b], a, b, f, v, lo, hi, rng)
                changed += [a, b]
        for op in MUTATIONS:
            for _ in range(getattr(s, op)):
                a = idx[k]
                k += 1
                pop[a] = self._mutate(op, pop[a], lo, hi, gen, rng)
                changed.append(a)
        return np.array(changed, dtype=int)

    def _keep_elite(
        self, pop: np.ndarray, f: np.ndarray, v: np.ndarray, best: tuple[np.ndarray, float, float]
    ) -> np.ndarray:
        """With elitism, put the best so far back in place of the worst when the generation
        lost it; the rank order after that.
        """
        order = rank_order(f, v)
        best_z, best_f, best_v = best
        if self.settings.elitism and _better_than(best_f, best_v, f[order[0]], v[order[0]]):
            worst = order[-1]
            pop[worst], f[worst], v[worst] = best_z, best_f, best_v
            order = rank_order(f, v)
        return order

    # ------------------------------------------------------------------ operators
    def _crossover(
        self,
        op: str,
        p1: np.ndarray,
        p2: np.ndarray,
        a: int,
        b: int,
        f: np.ndarray,
        v: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray]:
        if op == "arith":  # GAOT arithXover
            r = rng.random()
            return r * p1 + (1 - r) * p2, (1 - r) * p1 + r * p2
        if op == "simple":  # GAOT simpleXover: one cut point
            cut = rng.integers(1, len(p1)) if len(p1) > 1 else 0
            return np.r_[p1[:cut], p2[cut:]], np.r_[p2[:cut], p1[cut:]]
        # heuristic (GAOT heuristicXover): extrapolate beyond the better parent
        good, bad = (p1, p2) if _better_than(f[a], v[a], f[b], v[b]) else (p2, p1)
        for _ in range(self.settings.heuristic_retries):
            c = good + rng.random() * (good - bad)
            if np.all(c >= lo) and np.all(c <= hi):
                return c, good.copy()
        return good.copy(), good.copy()

    def _mutate(
        self,
        op: str,
        x: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        gen: int,
        rng: np.random.Generator,
    ) -> np.ndarray:
        x = x.copy()
        j = rng.integers(len(x))
        if op == "uniform":  # GAOT unifMutation
            x[j] = lo[j] + rng.random() * (hi[j] - lo[j])
        elif op == "boundary":  # GAOT boundaryMutation
            x[j] = lo[j] if rng.random() < 0.5 else hi[j]
        else:  # GAOT (multi)nonUnifMutation
            genes = range(len(x)) if op == "multi_non_uniform" else [j]
            frac = (1.0 - gen / self.settings.generations) ** self.settings.non_uniform_b
            for g in genes:
                delta = 1.0 - rng.random() ** frac
                if rng.random() < 0.5:
                    x[g] += (hi[g] - x[g]) * delta
                else:
                    x[g] -= (x[g] - lo[g]) * delta
        return x


def _better_than(f1: float, v1: float, f2: float, v2: float) -> bool:
    """Is (f1, v1) strictly better than (f2, v2) under feasibility-first ranking?"""
    if (v1 <= 0) != (v2 <= 0):
        return v1 <= 0
    return f1 < f2 if v1 <= 0 else v1 < v2
