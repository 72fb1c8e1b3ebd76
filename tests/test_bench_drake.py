"""benchmarks/bench_drake.py still runs against the package's current API and Drake's: the
smallest case (n = 12, one run) of the kinematic minimum-time comparison, and the torque
constraint it gives Drake against central differences. Timings are not asserted.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import bench_script

pytest.importorskip("pydrake")


@pytest.fixture(scope="module")
def bench_drake():
    yield from bench_script("bench_drake")


@pytest.mark.slow
def test_smallest_case_both_planners_pass_the_same_check(bench_drake):
    case = bench_drake.kinematic_case(12, runs=1)
    assert case.ours.status == "optimal" and case.ours.check.ok
    for d in (case.snopt, case.ipopt):
        assert d.success and d.check.ok, (d.solver, d.result, d.check)
        assert d.basis_diff < 1e-9  # Drake's clamped uniform basis is ours
        assert d.travel_time == pytest.approx(0.28198, abs=1e-4)
        assert d.solve.median > 0 and d.iterations != "?"
    # Drake's convex-hull bounds are conservative: ours is shorter, by linear programs within
    # 1e-5 of their proven lower bound, and by IPOPT (node bounds checked between the nodes)
    assert case.ours.solver == "lp" and case.ours.iterations > 0
    assert case.ours.lower_bound <= case.ours.travel_time <= case.ours.lower_bound * (1 + 1e-5)
    assert case.ours.travel_time == pytest.approx(0.281326, abs=1e-5)
    assert case.ours.ipopt.travel_time == pytest.approx(0.28150, abs=1e-4)
    assert case.ours.ipopt.status == "optimal" and case.ours.ipopt.check.ok
    assert case.ours.travel_time < case.ours.ipopt.travel_time < case.snopt.travel_time
    assert case.ours.travel_time < case.snopt.travel_time
    assert case.ours.solve.median > 0 and case.ours.ipopt.planner_solve.median > 0
    rows, _ = bench_drake.ratio_table([case])
    assert len(rows) == 3


def test_drake_torque_constraint_is_our_inverse_dynamics(bench_drake):
    from capaman_nlp.model import actuator_torques
    from capaman_nlp.model.bspline import ClampedBSpline

    n = 12
    p = bench_drake.kinematic_problem(n, torque=True)
    u = np.linspace(0.0, 1.0, 7)
    fun = bench_drake.torque_function(p, n, u)
    rng = np.random.default_rng(3)
    P = np.linspace(p.start_rad, p.end_rad, n).T + 0.02 * rng.standard_normal((3, n))
    x = np.concatenate([P.ravel(order="F"), [0.3]])
    y, J = fun(x)
    sp = ClampedBSpline(n, 3)
    q = [P @ sp.basis_matrix(u, k).T / 0.3**k for k in range(3)]
    np.testing.assert_allclose(y, actuator_torques(p, *q, "complete").ravel(order="F"), atol=1e-12)
    h = 1e-6
    fd = np.column_stack(
        [(fun(x + h * e)[0] - fun(x - h * e)[0]) / (2 * h) for e in np.eye(len(x))]
    )
    np.testing.assert_allclose(J, fd, atol=1e-5 * np.abs(J).max())
