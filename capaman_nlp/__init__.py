"""capaman_nlp: optimal rest-to-rest trajectories of the CaPaMan parallel manipulator.

What a user calls, imported here: read a problem (:func:`load_problem`), plan it
(:func:`solve`, or a :class:`Planner` to re-solve with new numbers), read and write
results (:func:`load_solution`, :func:`save_solution`, :meth:`Solution.sample`), run
studies (:func:`sweep`, :func:`sensitivity`), and the records they return. The physics
(:mod:`capaman_nlp.model`), the NLP (:mod:`capaman_nlp.transcription`) and the report
writers (:mod:`capaman_nlp.reports`) are reached through their subpackages.

Layers (each imports only from those before it; see docs/architecture.md):
``exceptions``/``units`` -> ``model`` -> ``problem`` -> ``records`` -> ``reports`` ->
``transcription`` -> ``planning`` -> ``studies`` -> ``apps``/``sim`` -> ``cli``.

Run as ``python -m capaman_nlp solve`` with figures, the package starts the figures'
process before the imports below (``python -m`` imports the package before it runs
``__main__``), so that it imports matplotlib while this process imports CasADi and
solves; the command's :class:`~capaman_nlp.reports.figures.PlotWorker` takes it over.
Imported in any other way, nothing is started.
"""
from __future__ import annotations

import sys as _sys

__version__ = "0.1.0"


def _draws_figures(argv: list[str]) -> bool:
    """Whether ``argv`` (the interpreter's own command line) is ``python [options] -m
    capaman_nlp solve ...`` without ``--no-plots`` or ``--help`` (or their abbreviations).
    """
    at = [k for k in range(len(argv) - 1) if argv[k] == "-m" and argv[k + 1] == "capaman_nlp"]
    rest = argv[at[0] + 2:] if at else []
    return rest[:1] == ["solve"] and not any(a == "-h" or a.startswith(("--h", "--no-p")) for a in rest)


def _serve_early(conn: object, parent_end: object) -> None:
    """The figures' process started here: what PlotWorker's own would do, after the imports."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the parent's to handle
    try:
        from .reports.figures import _serve
    except Exception:        # said by the PlotWorker that finds this process gone and forks one
        return
    _serve(conn, parent_end)


def _start_figures_process() -> None:
    """Start :func:`_serve_early` in a forked child, left as ``_figures_process`` (the
    process, this end of its pipe) for the PlotWorker; a daemon, ended at exit if unused.
    """
    import multiprocessing as mp
    if "fork" not in mp.get_all_start_methods():
        return
    ctx = mp.get_context("fork")
    conn, child = ctx.Pipe()
    proc = ctx.Process(target=_serve_early, args=(child, conn), daemon=True)
    proc.start()
    child.close()
    globals()["_figures_process"] = (proc, conn)


if _sys.argv[:1] == ["-m"] and _draws_figures(list(getattr(_sys, "orig_argv", []))):
    _start_figures_process()       # sys.argv[0] is "-m" while python -m locates the module

# the public API, after the figures' process (E402: not at the top on purpose)
from .exceptions import CapamanError, OutputError, ProblemError, SolverError, UnreachablePoseError  # noqa: E402
from .planning import GASettings, Planner, SolveOptions, solve  # noqa: E402
from .problem import Problem, load_problem, problem_from_dict  # noqa: E402
from .records import Metrics, Sensitivity, Solution, Status, Verification  # noqa: E402
from .reports.loading import load_solution  # noqa: E402
from .reports.solution_files import save_solution  # noqa: E402
from .studies import sensitivity, sweep  # noqa: E402

__all__ = ["CapamanError", "OutputError", "ProblemError", "SolverError", "UnreachablePoseError",
           "Problem", "load_problem", "problem_from_dict",
           "solve", "Planner", "SolveOptions", "GASettings",
           "Solution", "Status", "Metrics", "Verification", "Sensitivity",
           "load_solution", "save_solution", "sweep", "sensitivity"]
