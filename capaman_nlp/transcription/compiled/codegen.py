"""The per-node function and the C that CasADi generates for it.

The node function

    y(alpha[3] [rad], alpha'[3] [rad/s], alpha''[3] [rad/s^2], p[13]) -> y[11]
    y = (tau_i alpha_i' [W] (3), tau [N m] (3), s [m] (3), reach [-] (2))

depends on the crank states and the machine only, so one compiled library serves every
trajectory size (the NLP chains it to the control points: :mod:`.mapping`). CasADi
generates C for y and its Jacobian, common subexpressions eliminated.

Second derivatives (the exact-Hessian NLP) come from a second unit that holds the
reverse-mode function ``adj1`` (lambda^T dy/d(alpha, alpha', alpha'', p), lambda[11]) and
*its* Jacobian, i.e. the Hessian of the weighted outputs lambda^T y. CasADi's external
loads derivatives by name (``jac_F``, ``adj1_F``, ``jac_adj1_F``), so the MX graph of the
NLP, differentiated twice, runs that compiled Hessian at every node.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import casadi as ca

from ...model.machine import N_PARAM
from ..nodes import node_function


def node_y_function(model: str) -> ca.Function:
    """SX ``y(alpha[3], dalpha[3], ddalpha[3], p[13]) -> (11,)``: power, tau, s, reach."""
    q, dq, ddq = (ca.SX.sym(n, 3) for n in ("alpha", "dalpha", "ddalpha"))
    p = ca.SX.sym("p", N_PARAM)
    tau, s, reach = node_function(model)(q, dq, ddq, p)
    return ca.Function(
        f"capaman_node_{model}",
        [q, dq, ddq, p],
        [ca.vertcat(tau * dq, tau, s, reach)],
        ["alpha", "dalpha", "ddalpha", "p"],
        ["y"],
        {"cse": True},
    )


def generate_c(name: str, funs: list[ca.Function]) -> str:
    """The C source of ``funs`` in one unit ``name.c``, without a header."""
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)  # CasADi's generator writes into the working directory
        try:
            cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
            for f in funs:
                cg.add(f)
            cg.generate()
            return Path(f"{name}.c").read_text()
        finally:
            os.chdir(cwd)


def hessian_functions(fun: ca.Function) -> list[ca.Function]:
    """``adj1_F`` (reverse mode, one direction) and ``jac_adj1_F``: the names CasADi's
    external looks up for the reverse derivative of F and for the derivative of that.
    """
    adj = fun.reverse(1)
    return [adj, adj.jacobian()]
