"""The command line's arguments: every command, every option with its help and default."""

from __future__ import annotations

import argparse

from . import __version__

DEFAULT_PROBLEM = "capaman_prototype"  # an installed problem: works from any directory
PROBLEM_HELP = "problem YAML file, or the name of an installed problem (default: %(default)s)"
MODELS = ("simplified", "complete")
STARTS = ("initial", "ga", "multistart")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m capaman_nlp``."""
    ap = argparse.ArgumentParser(
        prog="python -m capaman_nlp",
        description="Optimal trajectory planning for the CaPaMan parallel manipulator.",
    )
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    ins = sub.add_parser(
        "inspect", help="start/end poses and the initial trajectory's E, J and torques"
    )
    ins.add_argument("--problem", default=DEFAULT_PROBLEM, help=PROBLEM_HELP)
    co = sub.add_parser(
        "compile", help="build (or find) the compiled per-node derivatives in the cache"
    )
    co.add_argument(
        "--model",
        choices=MODELS + ("both",),
        default="both",
        help="which model (default: %(default)s)",
    )
    _solve_parser(sub)
    _study_parsers(sub)
    _app_parsers(sub)
    return ap


def _quiet(p: argparse.ArgumentParser, progress: bool = False) -> None:
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    if progress:
        p.add_argument(
            "--progress",
            action="store_true",
            help="show progress on stderr even when it is not a terminal "
            "(default: only on a terminal)",
        )


def _problem_model_out(p: argparse.ArgumentParser, out_default: str) -> None:
    p.add_argument("--problem", default=DEFAULT_PROBLEM, help=PROBLEM_HELP)
    p.add_argument(
        "--model",
        choices=MODELS,
        default="complete",
        help="inverse-dynamics model (default: %(default)s)",
    )
    p.add_argument("--out", default=None, help=f"output folder (default: {out_default})")


def _solve_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sol = sub.add_parser("solve", help="plan the optimal trajectory (eq. 15) and write the results")
    _problem_model_out(sol, "results/<problem>-<model>/")
    sol.add_argument(
        "--start",
        choices=STARTS,
        default="ga",
        help="IPOPT's initial guess: the problem's initial trajectory, the GA's best "
        "individual, or the --starts best distinct GA individuals (default: %(default)s)",
    )
    sol.add_argument(
        "--solver",
        choices=("ipopt", "ga"),
        default="ipopt",
        help="ipopt, or ga alone (the paper's method) (default: %(default)s)",
    )
    sol.add_argument(
        "--starts", type=int, default=4, help="multistart: number of starts (default: %(default)s)"
    )
    sol.add_argument(
        "--rng-seed", type=int, default=0, help="seed of the GA (default: %(default)s)"
    )
    sol.add_argument("--ga-population", type=int, default=None, help="GA population (default: 80)")
    sol.add_argument(
        "--ga-generations", type=int, default=None, help="GA generations (default: 100)"
    )
    sol.add_argument(
        "--ga-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any GA setting, e.g. selection_q=0.1, arith=3, uniform=2 (repeatable)",
    )
    sol.add_argument(
        "--hessian",
        choices=("limited-memory", "exact"),
        default="limited-memory",
        help="IPOPT Hessian (default: %(default)s)",
    )
    sol.add_argument(
        "--nodes-per-span",
        type=int,
        default=None,
        help="Gauss-Legendre nodes per knot span (default: the problem's)",
    )
    sol.add_argument(
        "--rate",
        type=float,
        default=1000.0,
        help="samples per second of trajectory.csv, rounded so that Tt is a whole number of "
        "steps (default: %(default)s)",
    )
    sol.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    sol.add_argument(
        "--animate",
        action="store_true",
        help="also write motion.gif: the mechanism moving, "
        "the plan over its initial trajectory, slow motion stated",
    )
    _quiet(sol, progress=True)


def _study_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sw = sub.add_parser(
        "sweep", help="a parameter sweep or epsilon-constraint front from a study file"
    )
    sw.add_argument("study", help="study YAML (see problems/studies/)")
    sw.add_argument("--workers", type=int, default=1, help="local processes (default: %(default)s)")
    sw.add_argument("--out", default=None, help="output folder (default: results/<study name>/)")
    sw.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run the blocks on a Dask cluster (extra 'distributed'; default: local)",
    )
    sw.add_argument(
        "--worker-timeout",
        type=float,
        default=60.0,
        help="Dask: give up (exit 3) after this many seconds with no worker (default: %(default)s)",
    )
    sw.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    sw.add_argument(
        "--fresh",
        action="store_true",
        help="solve every point again: ignore the journal and the points of an earlier run",
    )
    _quiet(sw, progress=True)
    se = sub.add_parser("sensitivity", help="binding limits and df*/dp of the optimum")
    _problem_model_out(se, "results/<problem>-<model>-sensitivity/")
    se.add_argument(
        "--start",
        choices=STARTS,
        default="ga",
        help="IPOPT's initial guess, as for solve (default: %(default)s)",
    )
    se.add_argument("--rng-seed", type=int, default=0, help="seed of the GA (default: %(default)s)")
    se.add_argument(
        "--key",
        action="append",
        default=None,
        metavar="DOTTED.KEY",
        help="a parameter to differentiate by (repeatable; default: every number of the problem)",
    )
    _quiet(se)


def _app_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    pa = sub.add_parser("paper", help="redo the paper's four cases: report and figures")
    pa.add_argument("--out", default="results/paper", help="output folder (default: %(default)s)")
    pa.add_argument(
        "--problems",
        default=None,
        help="folder of the two machines' files (default: the installed problems)",
    )
    pa.add_argument("--rng-seed", type=int, default=0, help="seed of the GA (default: %(default)s)")
    pa.add_argument(
        "--execute",
        action="store_true",
        help="also execute each plan closed loop in MuJoCo, nominal "
        "and with mass errors: execution.md, execution.png (extra 'sim'; docs/execution.md)",
    )
    _quiet(pa, progress=True)
    ex = sub.add_parser("export", help="write a solution as a ROS JointTrajectory (JSON) or CSV")
    ex.add_argument("result", help="a solve output folder (with solution.json)")
    ex.add_argument(
        "--format",
        choices=("joint-trajectory", "csv", "gif"),
        default="joint-trajectory",
        help="joint-trajectory: trajectory_msgs/JointTrajectory-shaped JSON; csv; gif: the motion "
        "(default: %(default)s)",
    )
    ex.add_argument(
        "--rate",
        type=float,
        default=100.0,
        help="samples per second: every step is 1/rate but the last, which ends at Tt "
        "(default: %(default)s)",
    )
    ex.add_argument(
        "--exact-end-rate",
        action="store_true",
        help="round the rate so that Tt is a whole number of equal steps instead",
    )
    ex.add_argument("--out", default=None, help="output folder (default: RESULT/export-FORMAT/)")
    ex.add_argument(
        "--force",
        action="store_true",
        help="export a plan whose status is not ok (default: refuse)",
    )
    _quiet(ex)
    _replay_parser(sub)


def _execution_options(rp: argparse.ArgumentParser) -> None:
    """``replay``'s execution group: the controller, its gains and rate, sensor noise, the
    model error of the simulated mechanism, and how long it runs (docs/execution.md).
    """
    ex = rp.add_argument_group("execution (docs/execution.md)")
    ex.add_argument(
        "--control",
        choices=("open-loop", "computed-torque", "pd"),
        default="computed-torque",
        help="the plan's torques alone, plus PD feedback, or PD feedback plus gravity compensation "
        "(default: %(default)s)",
    )
    ex.add_argument(
        "--mechanism",
        choices=MODELS,
        default="complete",
        help="the mechanism executed: every body (the robot) or the platform alone "
        "(default: %(default)s)",
    )
    ex.add_argument(
        "--bandwidth",
        type=float,
        default=10.0,
        metavar="HZ",
        help="closed-loop bandwidth: Kp = M_ii w^2, Kd = 2 zeta M_ii w (default: %(default)s)",
    )
    ex.add_argument(
        "--damping", type=float, default=1.0, help="closed-loop damping zeta (default: %(default)s)"
    )
    ex.add_argument(
        "--kp",
        type=float,
        nargs="+",
        default=None,
        metavar="N_M_PER_RAD",
        help="explicit Kp, one value or three (one per leg), instead of the bandwidth's",
    )
    ex.add_argument(
        "--kd",
        type=float,
        nargs="+",
        default=None,
        metavar="N_M_S_PER_RAD",
        help="explicit Kd, one value or three (one per leg), instead of the bandwidth's",
    )
    ex.add_argument(
        "--control-rate",
        type=float,
        default=1000.0,
        metavar="HZ",
        help="feedback sampling rate, zero-order hold in between (default: %(default)s)",
    )
    ex.add_argument(
        "--noise-deg",
        type=float,
        default=0.0,
        help="white noise on the measured crank angles, standard deviation [deg] "
        "(default: %(default)s)",
    )
    ex.add_argument(
        "--seed", type=int, default=0, help="seed of the sensor noise (default: %(default)s)"
    )
    ex.add_argument(
        "--perturb",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="model error: a machine key of the simulated mechanism, e.g. masses.payload=0.5, "
        "masses.platform=+10%%, geometry.h=+0.002 (repeatable; the plan stays nominal)",
    )
    ex.add_argument(
        "--settle",
        type=float,
        default=0.5,
        metavar="S",
        help="time held at the end pose after the motion (default: %(default)s)",
    )
    ex.add_argument(
        "--cycles", type=int, default=1, help="times round a cycle task (default: %(default)s)"
    )


def _replay_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    rp = sub.add_parser(
        "replay",
        help="replay a solution's torques open-loop in MuJoCo, then execute it "
        "closed loop, with model error if asked (extra 'sim')",
    )
    rp.add_argument("result", help="a solve output folder (with solution.json)")
    rp.add_argument(
        "--engine",
        choices=("mujoco",),
        default="mujoco",
        help="physics engine (default: %(default)s)",
    )
    rp.add_argument(
        "--dt",
        type=float,
        default=None,
        help="time step [s] (default: 1e-4 for the complete model, 5e-5 for the simplified)",
    )
    rp.add_argument("--out", default=None, help="output folder (default: RESULT/replay/)")
    rp.add_argument(
        "--force",
        action="store_true",
        help="replay a plan whose status is not ok (default: refuse)",
    )
    rp.add_argument(
        "--scenario",
        default=None,
        metavar="NAME",
        help="a robust plan: replay and execute it on this scenario's machine "
        "(default: the nominal)",
    )
    _execution_options(rp)
    _quiet(rp)
