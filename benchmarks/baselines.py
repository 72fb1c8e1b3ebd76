"""Baseline optimisers on the same objective and constraints as the NLP (benchmarks only).

``slsqp``: SciPy SLSQP with finite-difference gradients on the reduced problem (free
control points and Tt; f = K1 E/E0 + K2 Tt/T0 + K3 J/J0 with E the node quadrature of
|tau alpha'| and J = max |D3 p| / Tt^3; torque, stroke and reachability at the same
nodes), evaluated through the same CasADi graphs as the NLP. Needs the ``bench`` extra.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from capaman_nlp.planning.verify import verify
from capaman_nlp.transcription import build_nlp


def reduced_functions(nlp):
    """(objective(z), constraints(z) >= 0, bounds, z0) of the reduced problem, z = (cp, Tt)."""
    b, g = nlp.blocks, nlp.groups
    G = ca.Function("g", [nlp.x, nlp.p], [nlp.g])
    M = nlp.funcs["metrics"]
    p = nlp.p0
    K = np.array(nlp.problem.objective.weights)
    T0 = nlp.problem.trajectory.initial_time
    nz = b.entries["cp"][1][0] * b.entries["cp"][1][1] + 1
    counter = {"f": 0, "g": 0}

    def full(z):
        x = np.zeros(b.size)
        x[b.slice("cp")] = z[:-1]
        x[b.slice("Tt")] = z[-1]
        return x

    def objective(z):
        counter["f"] += 1
        _, E, Tt, J, E0, J0 = (float(v) for v in M(full(z), p))
        return K[0] * E / E0 + K[1] * Tt / T0 + K[2] * J / J0

    rows = np.r_[np.arange(g.slice("torque").start, g.slice("reach").stop)]
    lo, hi = nlp.lbg[rows], nlp.ubg[rows]
    keep_lo, keep_hi = np.isfinite(lo), np.isfinite(hi)

    def constraints(z):
        counter["g"] += 1
        v = np.array(G(full(z), p)).ravel()[rows]
        return np.concatenate([(v - lo)[keep_lo], (hi - v)[keep_hi]])

    bnds = list(zip(nlp.lbx[b.slice("cp")], nlp.ubx[b.slice("cp")])) + [
        tuple(nlp.problem.limits.time)
    ]
    z0 = np.append(nlp.x0[b.slice("cp")], nlp.x0[b.slice("Tt")])
    assert len(z0) == nz
    return objective, constraints, bnds, z0, full, counter


def slsqp(problem, model: str = "complete", maxiter: int = 500) -> dict:
    """Run SLSQP (finite-difference gradients); returns f, verification and timing."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    nlp = build_nlp(problem, model)
    objective, constraints, bnds, z0, full, counter = reduced_functions(nlp)
    r = minimize(
        objective,
        z0,
        method="SLSQP",
        bounds=bnds,
        constraints=[{"type": "ineq", "fun": constraints}],
        options={"maxiter": maxiter, "ftol": 1e-9},
    )
    wall = time.perf_counter() - t0
    x = full(r.x)
    cp, Tt = nlp.control_points(x), float(r.x[-1])
    m = nlp.metrics(cp, Tt)
    e_quad = float(nlp.funcs["metrics"](x, nlp.p0)[1])
    v = verify(problem, model, cp, Tt, e_quad)
    return {
        "method": "SLSQP (FD gradients)",
        "success": bool(r.success),
        "message": r.message,
        "f": m.f,
        "E": m.E,
        "Tt": m.Tt,
        "J": m.J,
        "iterations": int(r.nit),
        "evaluations": counter["f"] + counter["g"],
        "wall_s": wall,
        "violated": v.violated,
        "max_violation": max(v.alpha_rad, v.stroke_m, v.torque_Nm),
    }
