"""The benchmark scripts' helpers still run against the package's current API (a private
call in bench_compiled.py broke when the planner's IPOPT learned its constraint rows, and
nothing noticed): the smallest cases, one run each; timings are not asserted.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def bench_compiled():
    sys.path.insert(0, str(BENCH))
    try:
        import bench_compiled

        yield bench_compiled
    finally:
        sys.path.remove(str(BENCH))


@pytest.mark.parametrize("compiled", [False, True])
def test_bench_compiled_solves_both_ways(bench_compiled, proto, compiled):
    p = proto.replace({"trajectory.control_points": 7})
    build, t, iterations, f = bench_compiled.solve_times(p, "simplified", compiled, 1)
    assert build > 0 and t > 0 and iterations > 0
    assert f == pytest.approx(0.86633, abs=5e-5)  # the same optimum both ways
