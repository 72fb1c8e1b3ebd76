"""``compiled_map``: the compiled per-node function over the NLP's nodes, chained to the
control points through the constant B-spline basis (the compiled counterpart of
:func:`capaman_nlp.transcription.nodes.node_map`).

At the N nodes whose basis rows are the columns of A_k (n, N), k-th derivative in the
normalised time u = t / Tt,

    alpha = cp A_0 [rad],  alpha' = cp A_1 / Tt [rad/s],  alpha'' = cp A_2 / Tt^2 [rad/s^2],

cp (3, n) the control points [rad] and Tt the duration [s]. The product is built in MX with
the basis's structural zeros, so each node's Jacobian keeps the spline's support (degree +
1 control points per leg), and its cost grows with the number of nodes only.
"""

from __future__ import annotations

import casadi as ca

from ...model.machine import N_PARAM


def compiled_map(fun: ca.Function, n: int, A: list[ca.DM]) -> ca.Function:
    """MX ``nodes(cp[3 x n], Tt, p) -> (power, tau, s, reach)`` at the N points whose basis
    rows are the columns of A[k] (n, N): alpha = cp A0, alpha' = cp A1 / Tt, alpha'' = cp A2 / Tt^2.
    ``fun`` is the per-node function y (:func:`.codegen.node_y_function`, compiled).
    """
    N = A[0].shape[1]
    A = [ca.sparsify(ca.DM(a)) for a in A]  # structural zeros: the Jacobian keeps the support
    CP, TT, P = ca.MX.sym("cp", 3, n), ca.MX.sym("Tt"), ca.MX.sym("p", N_PARAM)
    alpha = ca.mtimes(CP, A[0])
    dalpha = ca.mtimes(CP, A[1]) / TT
    ddalpha = ca.mtimes(CP, A[2]) / TT**2
    Y = fun.map(N, "serial")(alpha, dalpha, ddalpha, ca.repmat(P, 1, N))
    return ca.Function(
        "nodes_compiled",
        [CP, TT, P],
        [Y[0:3, :], Y[3:6, :], Y[6:9, :], Y[9:11, :]],
        ["cp", "Tt", "p"],
        ["power", "tau", "s", "reach"],
    )
