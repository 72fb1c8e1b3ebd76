"""Per-node CasADi graphs of the transcription: the quantities the NLP needs at one
quadrature node or constraint point, and their map over all nodes.

At a node with basis rows b_k (k-th u-derivative of the B-spline basis at the node),
alpha = cp b0, alpha' = cp b1 / Tt, alpha'' = cp b2 / Tt^2, and the node returns the
actuator power tau_i alpha_i' [W], the torques tau [N m], the strokes s [m] and the
reachability margins of the direct kinematics (see :mod:`capaman_nlp.model.kinematics`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..model.dynamics import check_model, torque_expressions
from ..model.kinematics import pose_expressions
from ..model.machine import N_PARAM


def node_function(model: str) -> ca.Function:
    """SX ``node(alpha, dalpha, ddalpha, p) -> (tau[3], s[3], reach[2])`` for one node."""
    check_model(model)
    x = [ca.SX.sym(n, 3) for n in ("alpha", "dalpha", "ddalpha")]
    p = ca.SX.sym("p", N_PARAM)
    _, _, s, reach = pose_expressions(x[0], p)
    return ca.Function(
        f"node_{model}",
        [*x, p],
        [torque_expressions(x[0], x[1], x[2], p, model), s, reach],
        ["alpha", "dalpha", "ddalpha", "p"],
        ["tau", "s", "reach"],
    )


def spline_node_function(model: str, n: int) -> ca.Function:
    """SX ``node(cp[3x n], Tt, b0[n], b1[n], b2[n], p) -> (power[3], tau[3], s[3], reach[2])``.

    One quadrature node, from the control points: alpha = cp b0, alpha' = cp b1 / Tt,
    alpha'' = cp b2 / Tt^2 (b_k: the basis row of the k-th u-derivative at the node).
    Keeping the spline inside the SX function lets CasADi differentiate the whole node
    in one SX sweep; mapped over the nodes, its Jacobian costs a few ms (4x less than
    differentiating the same chain through MX matrix products).
    """
    cp, T = ca.SX.sym("cp", 3, n), ca.SX.sym("Tt")
    b = [ca.SX.sym(f"b{k}", n) for k in range(3)]
    p = ca.SX.sym("p", N_PARAM)
    al, dal, ddal = (ca.mtimes(cp, b[k]) / T**k for k in range(3))
    tau, s, reach = node_function(model)(al, dal, ddal, p)  # inlined: SX in, SX out
    return ca.Function(
        f"spline_node_{model}",
        [cp, T, *b, p],
        [tau * dal, tau, s, reach],
        ["cp", "Tt", "b0", "b1", "b2", "p"],
        ["power", "tau", "s", "reach"],
    )


def node_map(model: str, n: int, A: list[np.ndarray], custom_jacobian: bool) -> ca.Function:
    """MX-callable ``nodes(cp[3 x n], Tt, p[13]) -> (power, tau, s, reach)``, each (rows, N),
    at the N nodes whose basis rows are the columns of ``A[k]`` (n, N), k = 0, 1, 2.

    With ``custom_jacobian`` the Jacobian that CasADi uses is the map of the per-node
    symbolic (SX) Jacobian, assembled block by block, instead of forward sweeps through
    the map (one per free control point): the same numbers, ~4x faster here. Second
    derivatives are not provided that way, so the exact-Hessian build does without it.
    """
    f = spline_node_function(model, n)
    N = A[0].shape[1]
    rows = [f.size1_out(k) for k in range(4)]  # 3, 3, 3, 2
    cp, T = ca.SX.sym("cp", 3, n), ca.SX.sym("Tt")
    b = [ca.SX.sym(f"b{k}", n) for k in range(3)]
    p = ca.SX.sym("p", N_PARAM)
    y = ca.vertcat(*f(cp, T, *b, p))  # (11,) one node
    fy = ca.Function("node_y", [cp, T, *b, p], [y]).map(N, "serial")
    CP, TT, P = ca.MX.sym("cp", 3, n), ca.MX.sym("Tt"), ca.MX.sym("p", N_PARAM)
    Adm = [ca.DM(a) for a in A]
    Y = ca.vec(fy(CP, TT, *Adm, P))  # node-major (11 N,)
    opts: dict[str, Any] = {}
    if custom_jacobian:
        jy = ca.Function(
            "node_jac",
            [cp, T, *b, p],
            [ca.jacobian(y, ca.vec(cp)), ca.jacobian(y, T), ca.jacobian(y, p)],
        ).map(N, "serial")
        blocks = jy(CP, TT, *Adm, P)  # each (11, N * cols)

        def stack(m: Any, cols: int) -> Any:
            return ca.vertcat(*[m[:, k * cols : (k + 1) * cols] for k in range(N)])

        Yn = ca.MX.sym("y", Y.sparsity())
        jac = ca.Function(
            "jac_nodes_y",
            [CP, TT, P, Yn],
            [stack(blocks[0], 3 * n), stack(blocks[1], 1), stack(blocks[2], N_PARAM)],
            ["cp", "Tt", "p", "out_y"],
            ["jac_y_cp", "jac_y_Tt", "jac_y_p"],
        )
        opts = {"custom_jacobian": jac, "jac_penalty": 0, "never_inline": True}
    G = ca.Function("nodes_y", [CP, TT, P], [Y], ["cp", "Tt", "p"], ["y"], opts)
    Ym = ca.reshape(G(CP, TT, P), sum(rows), N)
    offs = np.cumsum([0] + rows)
    outs = [Ym[offs[k] : offs[k + 1], :] for k in range(4)]
    return ca.Function(
        f"nodes_{model}", [CP, TT, P], outs, ["cp", "Tt", "p"], ["power", "tau", "s", "reach"]
    )
