"""Command line: ``python -m capaman_nlp {inspect,solve,sweep,sensitivity,paper,replay} ...``.

Thin by design: parse, call the library, print, map outcomes to exit codes
(0 success, 2 bad input, 3 solver failure or infeasible plan). No physics here.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import interrupts
from .cli_args import build_parser
from .reports.progress import Bar, ga_callback, wanted

if TYPE_CHECKING:
    from .problem import Problem

EXIT_OK, EXIT_INPUT, EXIT_FAILED = 0, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM, as shells report


def cmd_replay(args: argparse.Namespace) -> int:
    """``replay``: replay a solution folder in MuJoCo and execute it; exit 0 when the open-loop
    replay tracks.
    """
    from .exceptions import ProblemError
    from .sim.replay_report import replay_solution_dir

    if args.dt is not None and not 0 < args.dt <= 1e-2:
        raise ProblemError("--dt", args.dt, "must be in (0, 0.01] s")
    result = Path(args.result)
    out = Path(args.out) if args.out else result / "replay"
    _check_out(out, "replay", reading=result)
    settings = {
        "control": args.control,
        "perturb": args.perturb,
        "mechanism": args.mechanism,
        "bandwidth": args.bandwidth,
        "damping": args.damping,
        "kp": args.kp,
        "kd": args.kd,
        "control_rate": args.control_rate,
        "noise_deg": args.noise_deg,
        "seed": args.seed,
        "settle": args.settle,
        "cycles": args.cycles,
    }
    try:
        text, ok = replay_solution_dir(
            result,
            out=out,
            dt=args.dt,
            force=args.force,
            execution=settings,
            scenario=args.scenario,
        )
    except ProblemError as exc:  # an execution setting: name its option
        if exc.key not in settings:
            raise
        raise ProblemError("--" + exc.key.replace("_", "-"), exc.value, exc.reason) from None
    if not args.quiet:
        print(text)
        print(f"results: {out}/")
    return EXIT_OK if ok else EXIT_FAILED


def cmd_export(args: argparse.Namespace) -> int:
    """``export``: a solution folder as a controller's input (JointTrajectory JSON or CSV)."""
    from .exceptions import ProblemError
    from .reports.export import default_folder, export_result

    if not 1.0 <= args.rate <= 1e5:
        raise ProblemError("--rate", args.rate, "must be in [1, 100000] Hz")
    result = Path(args.result)
    out = Path(args.out) if args.out else default_folder(result, args.format)
    _check_out(out, "export", reading=result)
    path = export_result(
        result, args.format, args.rate, out, force=args.force, exact_end_rate=args.exact_end_rate
    )
    if not args.quiet:
        print(f"results: {path}/")
    return EXIT_OK


def cmd_paper(args: argparse.Namespace) -> int:
    """``paper``: redo the paper's four cases and print the report."""
    from .apps.paper import run_paper

    _check_out(args.out, "paper")
    from .problem import installed_problems

    folder = (
        Path(args.problems) if args.problems else installed_problems()["capaman_prototype"].parent
    )
    bar = Bar(4, "paper", "case", wanted(args.quiet, args.progress))
    execute = None
    if args.execute:  # the plans executed closed loop in MuJoCo (extra 'sim')
        from .sim.paper_execution import execute_paper

        execute = execute_paper
    try:
        out = run_paper(
            folder, Path(args.out), rng_seed=args.rng_seed, progress=bar.update_to, execute=execute
        )
    finally:
        bar.close()
    if not args.quiet:
        print((out / "report.md").read_text())
        print(f"results: {out}/")
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    """``sweep``: run a study file; exit 0 when any point solved."""
    from .exceptions import ProblemError
    from .studies import executes, load_study, sweep

    study = load_study(args.study)
    if args.workers < 1:
        raise ProblemError("--workers", args.workers, "must be >= 1")
    executor = None
    if executes(study):  # execution.* keys: each plan executed in MuJoCo (extra 'sim')
        from .sim.study_execution import StudyExecutor

        executor = StudyExecutor()
    out = Path(args.out) if args.out else Path("results") / study["name"]
    _check_out(out, "sweep")
    args.kept_on_signal = (
        f"the points finished so far are kept in {out.parent / (out.name + '.partial')}/ "
        "(the same command resumes there); nothing else was written"
    )

    bar = Bar(
        len(study["points"]), f"sweep {study['name']}", "point", wanted(args.quiet, args.progress)
    )
    t0 = time.perf_counter()
    try:
        rows = sweep(
            study,
            workers=args.workers,
            out=out,
            dask=args.dask,
            progress=lambda done, total: bar.update_to(done),
            worker_timeout=args.worker_timeout,
            plots=not args.no_plots,
            fresh=args.fresh,
            executor=executor,
        )
    finally:
        bar.close()
    if not args.quiet:
        _print_sweep(study, rows, out, time.perf_counter() - t0, executor is not None)
    # a point that fails is a row of the table; the sweep itself failed only if none solved
    return EXIT_OK if any(r["ok"] for r in rows) else EXIT_FAILED


def _print_sweep(
    study: dict[str, Any], rows: Sequence[Any], out: Path, wall: float, executed: bool
) -> None:
    """``sweep``'s console report: the points by status, the non-dominated ones, the rate,
    the executions and the points taken from an earlier run's journal.
    """
    from collections import Counter

    counts = ", ".join(f"{v} {k}" for k, v in sorted(Counter(r["status"] for r in rows).items()))
    if study["mode"] == "epsilon":
        print(
            "mode epsilon: each point minimises E [J] (its f column is E/E0) "
            "subject to its J and Tt bounds"
        )
    reused = sum(r.journaled for r in rows)
    print(
        f"study {study['name']}: {len(rows)} points "
        f"({counts}; {sum(r['ok'] for r in rows)} verified), "
        f"{sum(r.get('pareto', False) for r in rows)} non-dominated; {wall:.1f} s "
        f"({(len(rows) - reused) / wall:.2f} points/s solved here)"
    )
    if executed:
        print(_executed_line(rows))
    if reused:
        print(
            f"{reused} of {len(rows)} points were taken from the journal of an earlier run, "
            "not solved again (--fresh solves every point)"
        )
    print(f"results: {out}/")


def _executed_line(rows: Sequence[dict[str, Any]]) -> str:
    """How many points a sweep executed, on how many plans, and how many executions failed."""
    from .studies.executing import plan_key

    ran = [r for r in rows if "execution" in r]
    plans = {plan_key(r["point"]) for r in ran}
    failed = sum("execution_error" in r for r in rows)
    return (
        f"executed in MuJoCo: {len(ran)} points on {len(plans)} "
        f"plan{'s' * (len(plans) != 1)} (points that "
        "differ only in execution.* keys share one solve)"
        + (f"; {failed} executions failed (execution_error in table.csv)" if failed else "")
    )


def cmd_sensitivity(args: argparse.Namespace) -> int:
    """``sensitivity``: solve, then write df*/dtheta and the binding limits."""
    from .reports.sensitivity_files import write_sensitivity
    from .studies.sensitivities import sensitivity

    problem = _load(args.problem)
    out = (
        Path(args.out) if args.out else Path("results") / f"{problem.name}-{args.model}-sensitivity"
    )
    _check_out(out, "sensitivity")
    sol, sens = sensitivity(
        problem, args.model, keys=args.key, start=args.start, rng_seed=args.rng_seed
    )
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


def cmd_compile(args: argparse.Namespace) -> int:
    """``compile``: warm the cache of compiled derivatives (once per machine and CasADi version)."""
    from .transcription.compiled import build_library

    models = ("simplified", "complete") if args.model == "both" else (args.model,)
    for model in models:
        t = time.perf_counter()
        try:
            path, built = build_library(model)
        except OSError as exc:
            print(
                f"{model}: no compiled derivatives ({exc}); the interpreted graph will be used",
                file=sys.stderr,
            )
            return EXIT_FAILED
        print(f"{model}: {'built' if built else 'cached'} {path} ({time.perf_counter() - t:.1f} s)")
    return EXIT_OK


def cmd_inspect(args: argparse.Namespace) -> int:
    """``inspect``: poses and the initial trajectory of a problem."""
    from .apps.inspect import overview
    from .problem import installed_problems

    print(overview(_load(args.problem)))
    print("\ninstalled problems (--problem NAME): " + ", ".join(installed_problems()))
    return EXIT_OK


def _solve_options(args: argparse.Namespace) -> Any:
    """The :class:`SolveOptions` of ``solve``'s flags (GA settings checked here)."""
    from .planning.ga import GASettings
    from .planning.options import SolveOptions

    sizes = (("population", args.ga_population), ("generations", args.ga_generations))
    ga = GASettings.from_strings(args.ga_option, **{k: v for k, v in sizes if v is not None})
    return SolveOptions(
        start=args.start,
        solver=args.solver,
        starts=args.starts,
        ga=ga,
        rng_seed=args.rng_seed,
        hessian=args.hessian,
        nodes_per_span=args.nodes_per_span,
    )


def _print_solution(sol: Any, out: Path, wall: float) -> None:
    """``solve``'s console report: E, the summary table, the status line and what failed."""
    from .reports.scenario_files import scenario_summary
    from .reports.solution_files import (
        ends_line,
        energy_words,
        solver_line,
        stage_table,
        summary_table,
    )

    s = sol.solver
    print(f"{sol.problem.name}, {sol.model} model, E = {energy_words(sol)}\n")
    print(summary_table(sol) + "\n")
    if len(sol.stages) > 1:
        print(stage_table(sol) + "\n")
    detail = solver_line(sol).replace("IPOPT: ", "IPOPT ").replace("GA alone: ", "GA alone, ")
    print(
        f"status: {sol.status} ({detail}; build {s.build_time_s:.2f} s, "
        f"solve {s.solve_time_s:.2f} s, total {wall:.2f} s)"
    )
    if sol.verification.violated and s.name != "precheck":
        print("violated on the 1 kHz grid: " + ", ".join(sol.verification.violated))
    if (line := scenario_summary(sol)) is not None:
        print(line)
    if max(sum(sol.verification.end_steps.values(), [0.0])) > 1e-9:
        print(ends_line(sol))
    print(f"results: {out}/")


def cmd_solve(args: argparse.Namespace) -> int:
    """``solve``: plan, verify and write the result folder; exit 0 only for a verified plan."""
    from .exceptions import ProblemError
    from .planning.solving import solve
    from .reports.solution_files import save_solution, solver_line

    t0 = time.perf_counter()
    problem = _load(args.problem)
    if args.nodes_per_span is not None and args.nodes_per_span < 1:
        raise ProblemError("--nodes-per-span", args.nodes_per_span, "must be >= 1")
    out = Path(args.out) if args.out else Path("results") / f"{problem.name}-{args.model}"
    _check_out(out, "solve")
    if not 1.0 <= args.rate <= 1e5:
        raise ProblemError("--rate", args.rate, "must be in [1, 100000] Hz")
    options = _solve_options(args)
    show = options.uses_ga and wanted(args.quiet, args.progress)
    bar = Bar(options.ga.generations, "GA", "generation", show)
    if bar.enabled:
        options = options.replace(progress=ga_callback(bar))
    worker = None
    if not args.no_plots:
        from .reports.plot_worker import PlotWorker

        worker = PlotWorker()  # imports matplotlib on the other core while we solve
    try:
        sol = solve(problem, args.model, options)
        bar.close()
        save_solution(
            sol, out, plots=not args.no_plots, worker=worker, rate=args.rate, animate=args.animate
        )
    finally:
        bar.close()
        if worker is not None:
            worker.close()
    if not args.quiet:
        _print_solution(sol, out, time.perf_counter() - t0)
    if not sol.ok and args.quiet:
        why = f" ({solver_line(sol)})" if sol.solver.name == "precheck" else ""
        print(f"status: {sol.status}{why}", file=sys.stderr)
    return EXIT_OK if sol.ok else EXIT_FAILED


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    import warnings

    from .exceptions import ProblemError, SolverError

    args = build_parser().parse_args(argv)
    # one line per warning on stderr, without the source line
    warnings.formatwarning = lambda msg, cat, *a, **k: f"warning: {msg}\n"
    previous = signal.signal(signal.SIGTERM, _terminate)
    # Ctrl-C as the default handler raises it, but remembered (.interrupts); an ignored
    # SIGINT (a background job) stays ignored
    before = signal.getsignal(signal.SIGINT)
    if before is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt)
    try:
        return {
            "inspect": cmd_inspect,
            "solve": cmd_solve,
            "sweep": cmd_sweep,
            "sensitivity": cmd_sensitivity,
            "paper": cmd_paper,
            "replay": cmd_replay,
            "export": cmd_export,
            "compile": cmd_compile,
        }[args.command](args)
    except ProblemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as exc:
        print(f"solver error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    # Ctrl-C or SIGTERM (temporary folders are removed on the way out), also when it landed
    # inside a CasADi call made from C and came out as a SystemError
    except (KeyboardInterrupt, _Terminated, SystemError) as exc:
        cause = _signal_cause(exc)
        if cause is None:
            raise
        word, code = (
            ("interrupted", EXIT_INTERRUPTED)
            if isinstance(cause, KeyboardInterrupt)
            else ("terminated", EXIT_TERMINATED)
        )
        print(f"{word}: {getattr(args, 'kept_on_signal', 'nothing was written')}", file=sys.stderr)
        return code
    finally:
        signal.signal(signal.SIGTERM, previous)
        if before is signal.default_int_handler:
            signal.signal(signal.SIGINT, before)
        interrupts.clear()


def _signal_cause(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt or SIGTERM behind ``exc``: a signal that lands inside a CasADi
    call made from C (numpy calling DM.__array__) comes out as "SystemError: ... returned a
    result with an exception set", chained from it.
    """
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, (KeyboardInterrupt, _Terminated)):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanup (temporary folders) runs."""


def _terminate(signum: int, frame: object) -> None:
    exc = _Terminated()
    interrupts.remember(exc)
    raise exc


def _interrupt(signum: int, frame: object) -> None:
    exc = KeyboardInterrupt()
    interrupts.remember(exc)
    raise exc


def main_entry() -> None:
    """Console-script entry point."""
    sys.exit(run())


def run(argv: Sequence[str] | None = None) -> int:
    """:func:`main`, ending quietly when the reader of stdout goes away (``inspect | head``),
    as other command-line tools do: no BrokenPipeError traceback.
    """
    try:
        code = main(argv)
        sys.stdout.flush()
    except BrokenPipeError:
        # Python flushes stdout again at exit; point it at devnull so that flush cannot fail
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    return code
