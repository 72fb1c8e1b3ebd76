"""Minimum time against the peers: Ruckig (kinematic limits) and toppra (torque limits).

Run: ``python benchmarks/bench_min_time.py [--runs 3]`` (needs ``pip install -e '.[bench]'``);
writes the "Minimum time" section of ``results/benchmarks.md`` (the rest of the file is
``bench_compare.py``'s).

1. Kinematic limits (|v| <= 1.5 rad/s, |a| <= 25 rad/s^2, |j| <= 600 rad/s^3 per leg), rest to
   rest with zero end accelerations: Ruckig computes the time-optimal profile exactly; ours
   minimises Tt (weights 0, 1, 0) over cubic B-splines with n control points.
2. Torque limits (|tau_i| <= 1 N m, complete model): toppra re-times a fixed geometric path
   time-optimally (its torque constraint is built from our inverse dynamics); ours also
   chooses the path. toppra is run on our own optimal path and on the straight initial one.
"""

from __future__ import annotations

import time

import numpy as np
from common import ROOT, median_time, publish, runs_argument  # noqa: E402

from capaman_nlp import load_problem, solve  # noqa: E402
from capaman_nlp.model import actuator_torques  # noqa: E402
from capaman_nlp.model.bspline import ClampedBSpline  # noqa: E402

V, A, J, TAU = 1.5, 25.0, 600.0, 1.0


def ruckig_duration(problem) -> tuple[float, float]:
    import ruckig

    inp = ruckig.InputParameter(3)
    inp.current_position, inp.target_position = problem.start_rad.tolist(), problem.end_rad.tolist()
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = (
        inp.target_acceleration
    ) = [0.0] * 3
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [V] * 3, [A] * 3, [J] * 3
    traj = ruckig.Trajectory(3)
    t = time.perf_counter()
    ruckig.Ruckig(3).calculate(inp, traj)
    return traj.duration, time.perf_counter() - t


def toppra_duration(problem, model: str, cp: np.ndarray, degree: int = 3) -> tuple[float, float]:
    """Time-optimal re-timing of the path of control points ``cp`` under |tau| <= TAU.

    toppra wants a regular path (non-zero speed): the spline's own parameter stops at both
    ends (v = 0 there), so the path is resampled by arc length and interpolated by toppra.
    """
    import toppra as ta

    u = np.linspace(0.0, 1.0, 401)
    q = ClampedBSpline(cp.shape[1], degree).basis_matrix(u) @ cp.T  # (401, 3) rad
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    path = ta.SplineInterpolator(s / s[-1], q)

    def inv_dyn(q, qd, qdd):
        return actuator_torques(problem, q, qd, qdd, model)

    lim = np.tile([-TAU, TAU], (3, 1))
    tc = ta.constraint.JointTorqueConstraint(
        inv_dyn,
        lim,
        np.zeros(3),
        discretization_scheme=ta.constraint.DiscretizationType.Interpolation,
    )
    t = time.perf_counter()
    algo = ta.algorithm.TOPPRA(
        [tc], path, gridpoints=np.linspace(0, 1, 401), parametrizer="ParametrizeConstAccel"
    )
    traj = algo.compute_trajectory(0, 0)
    if traj is None:
        raise RuntimeError(
            "FailUncontrollable (toppra: 'the path is not controllable, or is badly conditioned')"
        )
    return float(traj.duration), time.perf_counter() - t


def kinematic_rows(runs: int) -> list[str]:
    base = load_problem(ROOT / "problems" / "min_time.yaml").replace(
        {"limits.torque": [-50.0, 50.0]}
    )
    T_r, t_r = ruckig_duration(base)
    rows = [
        f"| planner | n | Tt [s] | Tt / Ruckig | solve time [s], median of {runs} |",
        "| :-- | --: | --: | --: | --: |",
        f"| Ruckig (time-optimal, exact) | - | {T_r:.5f} | 1.0000 | {t_r:.2e} |",
    ]
    for n in (12, 20, 30):
        p = base.replace({"trajectory.control_points": n})
        t_med, sol = median_time(lambda: solve(p, "complete", start="initial"), runs)  # noqa: B023
        rows.append(
            f"| capaman_nlp, weights (0, 1, 0) | {n} | {sol.travel_time:.5f} | "
            f"{sol.travel_time / T_r:.4f} | {t_med:.3f} ({sol.status}) |"
        )
    return rows


def torque_rows(runs: int) -> list[str]:
    base = load_problem(ROOT / "problems" / "min_time.yaml").replace(
        {
            "limits.velocity": None,
            "limits.acceleration": None,
            "limits.jerk": None,
            "limits.torque": [-TAU, TAU],
            "trajectory.boundary": "velocity",
            "trajectory.control_points": 12,
        }
    )
    t_med, sol = median_time(lambda: solve(base, "complete", start="initial"), runs)
    rows = [
        "| planner | path | Tt [s] | time [s] |",
        "| :-- | :-- | --: | --: |",
        f"| capaman_nlp, weights (0, 1, 0), v = 0 ends, n = 12 | optimised | {sol.travel_time:.5f} "
        f"| {t_med:.3f} ({sol.status}) |",
    ]
    for label, cp in (
        ("capaman_nlp's path", sol.control_points),
        ("straight initial path", base.initial_control_points_rad),
    ):
        try:
            T, t = toppra_duration(base, "complete", cp)
            rows.append(f"| toppra, re-timing | {label} | {T:.5f} | {t:.3f} |")
        except RuntimeError as exc:  # reported as it is: toppra's own verdict
            rows.append(f"| toppra, re-timing | {label} | failed: {exc} | - |")
    return rows


def main() -> None:
    runs = runs_argument(__doc__)
    text = "\n".join(
        [
            "## Minimum time against Ruckig and toppra",
            "",
            f"Produced by `python benchmarks/bench_min_time.py --runs {runs}`. Prototype, "
            "complete model, problems/min_time.yaml.",
            "",
            f"Kinematic limits |v| <= {V} rad/s, |a| <= {A} rad/s^2, |j| <= {J} rad/s^3, rest to "
            "rest with zero end accelerations (torque limits lifted):",
            "",
            *kinematic_rows(runs),
            "",
            f"Torque limits |tau_i| <= {TAU} N m (complete model). toppra re-times a given path "
            "(its ends may step in acceleration, as ours with v = 0 ends may); ours also chooses "
            "the path, so it may end below toppra on the straight path but not below toppra on its "
            "own:",
            "",
            *torque_rows(runs),
            "",
        ]
    )
    publish("min-time", text)


if __name__ == "__main__":
    main()
