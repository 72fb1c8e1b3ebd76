"""Command line: ``python -m capaman_nlp {inspect,solve,sweep,sensitivity,paper,replay} ...``.

Thin by design: parse, call the library, print, map outcomes to exit codes
(0 success, 2 bad input, 3 solver failure or infeasible plan). No physics here.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .problem import Problem

DEFAULT_PROBLEM = "problems/capaman_prototype.yaml"
MODELS = ("simplified", "complete")
STARTS = ("initial", "ga", "multistart")
EXIT_OK, EXIT_INPUT, EXIT_FAILED = 0, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143   # 128 + SIGINT, 128 + SIGTERM, as shells report


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m capaman_nlp",
                                 description="Optimal trajectory planning for the CaPaMan parallel manipulator.")
    sub = ap.add_subparsers(dest="command", required=True)
    ins = sub.add_parser("inspect", help="start/end poses and the initial trajectory's E, J and torques")
    ins.add_argument("--problem", default=DEFAULT_PROBLEM, help="problem YAML (default: %(default)s)")
    _solve_parser(sub)
    _study_parsers(sub)
    _app_parsers(sub)
    return ap


def _quiet(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _solve_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sol = sub.add_parser("solve", help="plan the optimal trajectory (eq. 15) and write the results")
    sol.add_argument("--problem", default=DEFAULT_PROBLEM, help="problem YAML (default: %(default)s)")
    sol.add_argument("--model", choices=MODELS, default="complete",
                     help="inverse-dynamics model (default: %(default)s)")
    sol.add_argument("--out", default=None, help="output folder (default: results/<problem>-<model>/)")
    sol.add_argument("--start", choices=STARTS, default="ga",
                     help="IPOPT's initial guess: the problem's initial trajectory, the GA's best "
                          "individual, or the --starts best distinct GA individuals (default: %(default)s)")
    sol.add_argument("--solver", choices=("ipopt", "ga"), default="ipopt",
                     help="ipopt, or ga alone (the paper's method) (default: %(default)s)")
    sol.add_argument("--starts", type=int, default=4, help="multistart: number of starts (default: %(default)s)")
    sol.add_argument("--rng-seed", type=int, default=0, help="seed of the GA (default: %(default)s)")
    sol.add_argument("--ga-population", type=int, default=None, help="GA population (default: 80)")
    sol.add_argument("--ga-generations", type=int, default=None, help="GA generations (default: 100)")
    sol.add_argument("--ga-option", action="append", default=[], metavar="KEY=VALUE",
                     help="any GA setting, e.g. selection_q=0.1, arith=3, uniform=2 (repeatable)")
    sol.add_argument("--hessian", choices=("limited-memory", "exact"), default="limited-memory",
                     help="IPOPT Hessian (default: %(default)s)")
    sol.add_argument("--nodes-per-span", type=int, default=None,
                     help="Gauss-Legendre nodes per knot span (default: the problem's)")
    sol.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    _quiet(sol)


def _study_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sw = sub.add_parser("sweep", help="a parameter sweep or epsilon-constraint front from a study file")
    sw.add_argument("study", help="study YAML (see problems/studies/)")
    sw.add_argument("--workers", type=int, default=1, help="local processes (default: %(default)s)")
    sw.add_argument("--out", default=None, help="output folder (default: results/<study name>/)")
    sw.add_argument("--dask", default=None, metavar="ADDRESS",
                    help="run the blocks on a Dask cluster (extra 'distributed'; default: local)")
    sw.add_argument("--worker-timeout", type=float, default=60.0,
                    help="Dask: give up (exit 3) after this many seconds with no worker (default: %(default)s)")
    _quiet(sw)
    se = sub.add_parser("sensitivity", help="binding limits and df*/dp of the optimum")
    se.add_argument("--problem", default=DEFAULT_PROBLEM, help="problem YAML (default: %(default)s)")
    se.add_argument("--model", choices=MODELS, default="complete",
                    help="inverse-dynamics model (default: %(default)s)")
    se.add_argument("--out", default=None, help="output folder (default: results/<problem>-<model>-sensitivity/)")
    se.add_argument("--start", choices=STARTS, default="ga",
                    help="IPOPT's initial guess, as for solve (default: %(default)s)")
    se.add_argument("--rng-seed", type=int, default=0, help="seed of the GA (default: %(default)s)")
    se.add_argument("--key", action="append", default=None, metavar="DOTTED.KEY",
                    help="a parameter to differentiate by (repeatable; default: every number of the problem)")
    _quiet(se)


def _app_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    pa = sub.add_parser("paper", help="redo the paper's four cases: report and figures")
    pa.add_argument("--out", default="results/paper", help="output folder (default: %(default)s)")
    pa.add_argument("--problems", default="problems", help="folder of the two machines' files (default: %(default)s)")
    pa.add_argument("--rng-seed", type=int, default=0, help="seed of the GA (default: %(default)s)")
    _quiet(pa)
    rp = sub.add_parser("replay", help="replay a solution's torques open-loop in MuJoCo (extra 'sim')")
    rp.add_argument("result", help="a solve output folder (with solution.json)")
    rp.add_argument("--engine", choices=("mujoco",), default="mujoco", help="physics engine (default: %(default)s)")
    rp.add_argument("--dt", type=float, default=1e-4, help="time step [s] (default: %(default)s)")
    rp.add_argument("--out", default=None, help="output folder (default: RESULT/replay/)")
    rp.add_argument("--force", action="store_true", help="replay a plan whose status is not ok (default: refuse)")
    _quiet(rp)


def cmd_replay(args: argparse.Namespace) -> int:
    """``replay``: replay a solution folder in MuJoCo; exit 0 when it tracks."""
    from .exceptions import ProblemError
    from .sim.replay_report import replay_solution_dir

    if not 0 < args.dt <= 1e-2:
        raise ProblemError("--dt", args.dt, "must be in (0, 0.01] s")
    result = Path(args.result)
    out = Path(args.out) if args.out else result / "replay"
    _check_out(out, "replay", reading=result)
    text, ok = replay_solution_dir(result, out=out, dt=args.dt, force=args.force)
    if not args.quiet:
        print(text)
        print(f"results: {out}/")
    return EXIT_OK if ok else EXIT_FAILED


def cmd_paper(args: argparse.Namespace) -> int:
    """``paper``: redo the paper's four cases and print the report."""
    from .apps.paper import run_paper

    _check_out(args.out, "paper")
    out = run_paper(Path(args.problems), Path(args.out), rng_seed=args.rng_seed)
    if not args.quiet:
        print((out / "report.md").read_text())
        print(f"results: {out}/")
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    """``sweep``: run a study file; exit 0 when any point solved."""
    from .exceptions import ProblemError
    from .studies import load_study, sweep

    study = load_study(args.study)
    if args.workers < 1:
        raise ProblemError("--workers", args.workers, "must be >= 1")
    out = Path(args.out) if args.out else Path("results") / study["name"]
    _check_out(out, "sweep")

    def progress(done: int, total: int) -> None:
        if not args.quiet and sys.stderr.isatty():
            sys.stderr.write(f"\rsweep {study['name']}: {done}/{total} points")
            sys.stderr.flush()
    t0 = time.perf_counter()
    rows = sweep(study, workers=args.workers, out=out, dask=args.dask, progress=progress,
                 worker_timeout=args.worker_timeout)
    wall = time.perf_counter() - t0
    if not args.quiet:
        if sys.stderr.isatty():
            sys.stderr.write("\n")
        ok = sum(r["ok"] for r in rows)
        print(f"study {study['name']}: {len(rows)} points, {ok} optimal and verified, "
              f"{sum(r.get('pareto', False) for r in rows)} non-dominated; {wall:.1f} s "
              f"({len(rows) / wall:.2f} points/s)")
        print(f"results: {out}/")
    # a point that fails is a row of the table; the sweep itself failed only if none solved
    return EXIT_OK if any(r["ok"] for r in rows) else EXIT_FAILED


def cmd_sensitivity(args: argparse.Namespace) -> int:
    """``sensitivity``: solve, then write df*/dtheta and the binding limits."""
    from .reports.sensitivity_files import write_sensitivity
    from .studies.sensitivities import sensitivity

    problem = _load(args.problem)
    out = Path(args.out) if args.out else Path("results") / f"{problem.name}-{args.model}-sensitivity"
    _check_out(out, "sensitivity")
    sol, sens = sensitivity(problem, args.model, keys=args.key, start=args.start, rng_seed=args.rng_seed)
    text = write_sensitivity(sol, sens, out)
    if not args.quiet:
        print(text)
        print(f"results: {out}/")
    return EXIT_OK if sol.ok else EXIT_FAILED


def _check_out(out: str | Path, kind: str, reading: Path | None = None) -> None:
    """Refuse, before any work, an output folder that the command may not replace."""
    from .reports.safety import MARKERS, check_target
    check_target(out, MARKERS[kind], reading=reading, probe=True)


def _load(path: str) -> Problem:
    from .problem import load_problem
    return load_problem(path)


def cmd_inspect(args: argparse.Namespace) -> int:
    """``inspect``: poses and the initial trajectory of a problem."""
    from .apps.overview import overview
    print(overview(_load(args.problem)))
    return EXIT_OK


def cmd_solve(args: argparse.Namespace) -> int:
    """``solve``: plan, verify and write the result folder; exit 0 only for a verified plan."""
    from .exceptions import ProblemError
    from .planning.ga import GASettings
    from .planning.options import SolveOptions
    from .planning.seeding import terminal_progress
    from .planning.strategies import solve
    from .reports.solution_files import ends_line, save_solution, solver_line, stage_table, summary_table

    t0 = time.perf_counter()
    problem = _load(args.problem)
    if args.nodes_per_span is not None and args.nodes_per_span < 1:
        raise ProblemError("--nodes-per-span", args.nodes_per_span, "must be >= 1")
    out = Path(args.out) if args.out else Path("results") / f"{problem.name}-{args.model}"
    _check_out(out, "solve")
    base = {k: v for k, v in (("population", args.ga_population), ("generations", args.ga_generations))
            if v is not None}
    ga = GASettings.from_strings(args.ga_option, **base)
    options = SolveOptions(start=args.start, solver=args.solver, starts=args.starts, ga=ga,
                           rng_seed=args.rng_seed, hessian=args.hessian, nodes_per_span=args.nodes_per_span)
    if options.uses_ga and not args.quiet:
        options = options.replace(progress=terminal_progress())
    worker = None
    if not args.no_plots:
        from .reports.figures import PlotWorker
        worker = PlotWorker()      # imports matplotlib on the other core while we solve
    try:
        sol = solve(problem, args.model, options)
        save_solution(sol, out, plots=not args.no_plots, worker=worker)
    finally:
        if worker is not None:
            worker.close()
    wall = time.perf_counter() - t0
    if not args.quiet:
        s = sol.solver
        print(f"{problem.name}, {sol.model} model, energy = {problem.objective.energy} work")
        print(summary_table(sol))
        if len(sol.stages) > 1:
            print(stage_table(sol))
        detail = solver_line(sol).replace("IPOPT: ", "IPOPT ").replace("GA alone: ", "GA alone, ")
        print(f"status: {sol.status} ({detail}; build {s.build_time_s:.2f} s, "
              f"solve {s.solve_time_s:.2f} s, total {wall:.2f} s)")
        if sol.verification.violated:
            print("violated on the 1 kHz grid: " + ", ".join(sol.verification.violated))
        if max(sum(sol.verification.end_steps.values(), [0.0])) > 1e-9:
            print(ends_line(sol))
        print(f"results: {out}/")
    if not sol.ok and args.quiet:
        print(f"status: {sol.status}", file=sys.stderr)
    return EXIT_OK if sol.ok else EXIT_FAILED


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    import warnings

    from .exceptions import ProblemError, SolverError

    args = _parser().parse_args(argv)
    # one line per warning on stderr, without the source line
    warnings.formatwarning = lambda msg, cat, *a, **k: f"warning: {msg}\n"
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return {"inspect": cmd_inspect, "solve": cmd_solve, "sweep": cmd_sweep,
                "sensitivity": cmd_sensitivity, "paper": cmd_paper, "replay": cmd_replay}[args.command](args)
    except ProblemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as exc:
        print(f"solver error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:             # temporary folders are removed on the way out
        print("interrupted: nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _Terminated:
        print("terminated: nothing was written", file=sys.stderr)
        return EXIT_TERMINATED
    finally:
        signal.signal(signal.SIGTERM, previous)


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanup (temporary folders) runs."""


def _terminate(signum: int, frame: object) -> None:
    raise _Terminated


def main_entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
