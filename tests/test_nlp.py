"""The built NLP, inspected without solving: blocks, bounds, f(initial) = 1, jerk, scaling."""

from __future__ import annotations

import numpy as np
import pytest

from capaman_nlp.model.sampling import energy, max_jerk
from capaman_nlp.transcription import build_nlp


@pytest.fixture(scope="module", params=["simplified", "complete"])
def built(request, proto):
    return build_nlp(proto, request.param)


def test_blocks_and_bounds(built, proto):
    n, N = (
        proto.trajectory.control_points,
        (n_spans := proto.trajectory.control_points - 3) * proto.transcription.nodes_per_span,
    )
    m = proto.trajectory.fixed_ends
    assert m == 3 and n_spans == built.spline.spans
    b = built.blocks
    assert b.entries["cp"][1] == (3, n - 2 * m) and b.entries["pp"][1] == (3, N)
    assert built.x.shape[0] == b.size == len(built.lbx) == len(built.ubx) == len(built.x0)
    assert built.g.shape[0] == built.groups.size == len(built.lbg)
    lim = proto.alpha_limits_rad
    np.testing.assert_array_equal(b.get(built.lbx, "cp"), np.repeat(lim[:, :1], n - 2 * m, 1))
    np.testing.assert_array_equal(b.get(built.ubx, "cp"), np.repeat(lim[:, 1:], n - 2 * m, 1))
    assert (built.lbx[b.slice("Tt")][0], built.ubx[b.slice("Tt")][0]) == proto.limits.time
    tq = built.groups.get(built.ubg, "torque") * built.scales["torque"][:, None]  # per leg
    np.testing.assert_allclose(tq, 5.0)


def test_control_points_carry_the_end_and_rest_conditions(built, proto):
    rng = np.random.default_rng(0)
    x = built.x0 + rng.normal(scale=0.01, size=len(built.x0))
    cp = built.control_points(x)
    np.testing.assert_array_equal(cp[:, 0], proto.start_rad)
    np.testing.assert_array_equal(cp[:, 1], proto.start_rad)
    np.testing.assert_array_equal(cp[:, -1], proto.end_rad)
    np.testing.assert_array_equal(cp[:, -2], proto.end_rad)


def test_objective_is_one_at_the_initial_trajectory(built, proto):
    f, E, Tt, J, E0, J0 = (float(v) for v in built.funcs["metrics"](built.x0, built.p0))
    assert f == pytest.approx(1.0, abs=1e-15)  # round-off of the quadrature only
    assert Tt == proto.trajectory.initial_time
    assert J0 == pytest.approx(max_jerk(proto.initial_control_points_rad, 0.3), rel=1e-14)
    # the NLP's quadrature E0 against the accurate integral
    cp0 = proto.initial_control_points_rad
    assert E0 == pytest.approx(
        energy(proto, built.model, cp0, 0.3, "absolute"), rel=5e-3
    )  # |p| has kinks
    m = built.metrics(cp0, 0.3)
    assert m.f == 1.0 and (m.E, m.J) == (E0, J0)


def test_initial_guess_is_feasible(built):
    import casadi as ca

    g = np.array(ca.Function("g", [built.x, built.p], [built.g])(built.x0, built.p0)).ravel()
    assert np.all(g >= built.lbg - 1e-12) and np.all(g <= built.ubg + 1e-12)
    assert np.all(built.x0 >= built.lbx) and np.all(built.x0 <= built.ubx)


def test_pack_round_trips(built, proto):
    cp = proto.initial_control_points_rad
    cp[:, 3] += 0.01
    x = built.pack(cp, 0.42)
    np.testing.assert_allclose(built.control_points(x), cp, atol=1e-15)
    assert x[built.blocks.slice("Tt")][0] == 0.42


def test_parameters_enter_without_rebuild(built, proto):
    """Another problem of the same structure changes only p and the bounds."""
    heavy = proto.replace(
        {"masses.platform": 5.0, "objective.weights": [1, 0, 0], "limits.time": [0.2, 0.4]}
    )
    p, lbx, ubx, lbg, ubg, x0 = built.with_problem(heavy)
    assert p[built.params.slice("model")][5] == 5.0
    np.testing.assert_array_equal(p[built.params.slice("K")], [1, 0, 0])
    assert (lbx[built.blocks.slice("Tt")][0], ubx[built.blocks.slice("Tt")][0]) == (0.2, 0.4)
    f = float(built.funcs["metrics"](x0, p)[0])
    assert f == pytest.approx(1.0, abs=1e-15)


def test_custom_node_jacobian_equals_plain_ad(proto):
    """The limited-memory build hands CasADi a block-assembled Jacobian of the nodes;
    it must be the Jacobian of the constraints, to round-off, everywhere.
    """
    import casadi as ca

    fast = build_nlp(proto, "complete", hessian="limited-memory")
    plain = build_nlp(proto, "complete", hessian="exact")
    rng = np.random.default_rng(4)
    x = fast.x0 + rng.normal(scale=1e-2, size=len(fast.x0))
    jf = ca.Function(
        "jf", [fast.x, fast.p], [ca.jacobian(fast.g, fast.x), ca.jacobian(fast.g, fast.p)]
    )
    jp = ca.Function(
        "jp", [plain.x, plain.p], [ca.jacobian(plain.g, plain.x), ca.jacobian(plain.g, plain.p)]
    )
    for a, b in zip(jf(x, fast.p0), jp(x, plain.p0)):
        a, b = np.array(a), np.array(b)
        assert np.abs(a - b).max() <= 1e-9 * max(1.0, np.abs(b).max())


@pytest.mark.parametrize(
    "name, changes",
    [
        ("capaman_prototype", {}),
        ("pick_and_place", {}),  # a task: segment times and junction states
        ("pick_and_place_payloads", {"objective.scenarios": "worst"}),  # the Ew epigraph
    ],
)
def test_the_quasi_newton_model_covers_the_spline_variables_only(name, changes):
    """NLP.quasi_newton_variables is True on the control points, the segment times and a
    task's junction states, and False on J, the power split and Ew, block by block.
    """
    from capaman_nlp import load_problem

    nlp = build_nlp(load_problem(name).replace(changes), "simplified", hessian="limited-memory")
    mask = nlp.quasi_newton_variables
    assert mask.shape == (nlp.blocks.size,)
    spline = {"cp", "Tt", "va"}
    assert spline <= set(nlp.blocks.entries) or name == "capaman_prototype"
    for block in nlp.blocks.entries:
        expected = block in spline
        assert mask[nlp.blocks.slice(block)].all() == expected, block
        assert mask[nlp.blocks.slice(block)].any() == expected, block
    assert 0 < mask.sum() < mask.size
