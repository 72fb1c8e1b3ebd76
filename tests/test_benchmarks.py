"""The benchmark scripts' helpers still run against the package's current API (a private
call in bench_compiled.py broke when the planner's IPOPT learned its constraint rows, and
nothing noticed): the smallest cases, one run each; timings are not asserted.
"""

from __future__ import annotations

import pytest
from helpers import bench_script


@pytest.fixture(scope="module")
def bench_compiled():
    yield from bench_script("bench_compiled")


@pytest.mark.parametrize("compiled", [False, True])
def test_bench_compiled_solves_both_ways(bench_compiled, proto, compiled):
    p = proto.replace({"trajectory.control_points": 7})
    build, t, iterations, f = bench_compiled.solve_times(p, "simplified", compiled, 1)
    assert build > 0 and t > 0 and iterations > 0
    assert f == pytest.approx(0.86633, abs=5e-5)  # the same optimum both ways


@pytest.fixture(scope="module")
def bench_iterations():
    yield from bench_script("bench_iterations")


def test_bench_iterations_variants_reach_the_solver(bench_iterations, proto, monkeypatch):
    """Each setting of VARIANTS is passed to solve() (an option that never arrived would
    measure the default under another name): the exact-Hessian variant solves with the exact
    Hessian, the update over all of x and a changed IPOPT option change the iteration count of
    the same problem, and the patched property is restored afterwards.
    """
    import capaman_nlp
    from capaman_nlp.transcription import build_nlp

    seen = []
    real = capaman_nlp.solve

    def spy(*args, **kwargs):
        sol = real(*args, **kwargs)
        seen.append(sol.solver)
        return sol

    monkeypatch.setattr(bench_iterations, "solve", spy)
    p = proto.replace({"trajectory.control_points": 8})
    counts = {}
    for setting, options in bench_iterations.VARIANTS.items():
        counts[setting] = bench_iterations.measure(p, "simplified", 1, "initial", **options)[0]
    names = list(bench_iterations.VARIANTS)
    exact = names.index("exact Hessian")
    assert seen[exact].hessian == "exact"
    assert all(s.hessian == "limited-memory" for k, s in enumerate(seen) if k != exact)
    default = bench_iterations.measure(p, "simplified", 1, "initial")[0]
    assert counts[names[0]] != default  # the update over all of x: another path (17 vs 23 here)
    assert any(c != default for s, c in counts.items() if s not in (names[0], "exact Hessian"))
    nlp = build_nlp(p, "simplified", hessian="limited-memory")  # the property is restored
    assert not nlp.quasi_newton_variables.all()
