"""What the figures cost a user: a whole ``solve`` with figures against the same without.

Run: ``python benchmarks/bench_figures.py [--runs 5] [--baseline DIR [--baseline-label L]]
[--tree DIR]``; writes the "figures" section of ``results/benchmarks.md`` (``--tree``: time
another checkout's commands instead, and print without writing).

1. Whole processes, ``python -m capaman_nlp solve --problem P --start initial --model
   complete --out TMP --quiet`` with figures and with ``--no-plots`` (and, with
   ``--baseline``, another checkout's with figures: before / after), for the prototype and
   pick_and_place: the commands run one after another in each round (load that comes and
   goes weighs on all), the median wall and CPU time of each, the ratio to ``--no-plots``
   and the median of the rounds' ratios; the issue's target is a ratio of at most 1.3
   (issue 24), and where it is not met the table says by how much.
2. In one warm process (matplotlib imported, one figure drawn before), each figure of the
   prototype's plan: built and saved fresh, and built from a prepared figure
   (``reports.plot_worker.prepare``, what the figures' process does while the solve runs);
   the median over the runs [s], from which ``plot_worker.COST`` is set.
3. Imports: the whole-process wall time of ``--help``, ``inspect`` and ``solve --no-plots``
   (median), and which of matplotlib, mujoco, distributed and tqdm each one imported.
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, publish  # noqa: E402

TARGET = 1.3
PROBLEMS = ("capaman_prototype", "pick_and_place")
HEAVY = ("matplotlib", "mujoco", "distributed", "tqdm")
COMMANDS = (["--help"], ["inspect"], ["solve", "--start", "initial", "--no-plots", "--quiet"])
#: Runs ``python -m capaman_nlp ARGS`` and prints, at exit, which HEAVY modules it imported.
PROBE = (
    "import atexit, runpy, sys\n"
    f"atexit.register(lambda: print('HEAVY', [m for m in {HEAVY!r} if m in sys.modules], "
    "file=sys.__stderr__))\n"
    "sys.argv = ['capaman_nlp'] + sys.argv[1:]\n"
    "runpy.run_module('capaman_nlp', run_name='__main__', alter_sys=True)\n"
)


def cpu_of_children() -> float:
    """User + system time [s] of the processes this one waited for, and theirs."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(args: list[str], tree: Path) -> tuple[float, str, float]:
    """(wall time [s], stderr, CPU time [s] of the process and the ones it waited for) of
    ``python ARGS`` run in ``tree`` (so that ``-m capaman_nlp`` is that checkout's package).
    """
    cpu, t = cpu_of_children(), time.perf_counter()
    r = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=tree)
    wall, cpu = time.perf_counter() - t, cpu_of_children() - cpu
    if r.returncode not in (0, 3):
        raise RuntimeError(f"{args} exited {r.returncode}: {r.stderr[-800:]}")
    return wall, r.stderr, cpu


def rounds(
    problem: str, runs: int, trees: dict[str, tuple[Path, list[str]]]
) -> dict[str, list[list[float]]]:
    """[wall times, CPU times] of ``runs`` rounds of ``solve --problem problem`` of every
    (tree, extra arguments) of ``trees``, one after another in each round (one untimed
    round first: the compiled library and the file caches warm).
    """
    out: dict[str, list[list[float]]] = {name: [[], []] for name in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs + 1):
            for name, (tree, extra) in trees.items():
                folder = Path(tmp) / f"{k}"
                wall, _, cpu = run(
                    [
                        "-m",
                        "capaman_nlp",
                        "solve",
                        "--problem",
                        problem,
                        "--start",
                        "initial",
                        "--model",
                        "complete",
                        "--out",
                        str(folder),
                        "--quiet",
                        *extra,
                    ],
                    tree,
                )
                if k:
                    out[name][0].append(wall)
                    out[name][1].append(cpu)
                if "--no-plots" not in extra and not any(folder.glob("*.png")):
                    raise RuntimeError(f"{problem}: no figures were written")
                shutil.rmtree(folder)
    return out


def verdict(ratio: float) -> str:
    """Met, or by how much the ratio misses :data:`TARGET`."""
    if ratio <= TARGET:
        return "met"
    return (
        f"not met: {ratio:.2f}x is {ratio / TARGET:.2f} times the target "
        f"({100 * (ratio / TARGET - 1):.0f} % over)"
    )


def whole_table(runs: int, tree: Path, baseline: Path | None, label: str) -> list[str]:
    lines = [
        "| problem | command | wall [s] | ratio to --no-plots (of the medians) | median ratio of "
        f"the rounds (min-max) | target <= {TARGET} | CPU [s] |",
        "| :-- | :-- | --: | --: | --: | :-- | --: |",
    ]
    trees = {"with figures": (tree, []), "--no-plots": (tree, ["--no-plots"])}
    if baseline is not None:
        trees[f"with figures, {label}"] = (baseline, [])
    med = statistics.median
    for problem in PROBLEMS:
        t = rounds(problem, runs, trees)
        none = t["--no-plots"][0]
        for name, (walls, cpus) in t.items():
            ratios = [a / b for a, b in zip(walls, none)]
            target = verdict(med(walls) / med(none)) if name != "--no-plots" else ""
            lines.append(
                f"| {problem} | {name} | {med(walls):.2f} | {med(walls) / med(none):.2f} | "
                f"{med(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f}) | {target} | "
                f"{med(cpus):.2f} |"
            )
            print(lines[-1], flush=True)
    return lines


def figure_table(runs: int) -> list[str]:
    """Each figure of the prototype's plan in one warm process: fresh and prepared."""
    from capaman_nlp import load_problem, solve
    from capaman_nlp.reports import figures as F
    from capaman_nlp.reports import plot_worker as W

    sol = solve(load_problem("capaman_prototype"), "complete", start="initial")
    sampling = []
    for _ in range(runs + 1):
        t = time.perf_counter()
        data = F.figure_data(sol)
        sampling.append(time.perf_counter() - t)
    W._warm_up()
    jobs = F._jobs(data)
    for fn, _ in jobs:  # every code path once
        F._save(fn(data), io.BytesIO())  # type: ignore[arg-type]
    times: dict[str, dict[str, list[float]]] = {
        name: {"fresh": [], "prepared": []} for _, name in jobs
    }
    for _ in range(runs):
        for kind in ("fresh", "prepared"):
            if kind == "prepared":
                W.prepare()
            for fn, name in jobs:
                t = time.perf_counter()
                F._save(fn(data), io.BytesIO())  # type: ignore[arg-type]
                times[name][kind].append(time.perf_counter() - t)
            W.discard_prepared()
    lines = [
        "| figure | fresh [s] | from a prepared figure [s] | plot_worker.COST |",
        "| :-- | --: | --: | --: |",
        f"| (figure_data: the initial trajectory and the plan on the 1 kHz grid) | "
        f"{statistics.median(sampling[1:]):.3f} | | |",
    ]
    for name, t2 in times.items():
        lines.append(
            f"| {name} | {statistics.median(t2['fresh']):.3f} | "
            f"{statistics.median(t2['prepared']):.3f} | {W.COST.get(name, 1.0):g} |"
        )
    sums = {
        k: sum(statistics.median(t2[k]) for t2 in times.values()) for k in ("fresh", "prepared")
    }
    lines.append(f"| all, one process | {sums['fresh']:.3f} | {sums['prepared']:.3f} | |")
    a, b = W.shares(jobs)
    share = [sum(statistics.median(times[n]["prepared"]) for _, n in s) for s in (a, b)]
    lines += [
        "",
        f"The two shares the figures' process and its copy draw (plot_worker.shares): "
        f"{', '.join(n for _, n in a)} ({share[0]:.2f} s prepared) and "
        f"{', '.join(n for _, n in b)} ({share[1]:.2f} s).",
    ]
    return lines


def import_table(runs: int, trees: dict[str, Path]) -> list[str]:
    """Wall time (median of ``runs``, the checkouts alternating) and the HEAVY modules
    imported, of each of :data:`COMMANDS` in each of ``trees``.
    """
    lines = [
        "| command | checkout | wall [s], median | imports of matplotlib, mujoco, distributed, "
        "tqdm |",
        "| :-- | :-- | --: | :-- |",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for args in COMMANDS:

            def out(k: object, args: list[str] = args) -> list[str]:
                return ["--out", f"{tmp}/s{k}"] if args[0] == "solve" else []

            walls: dict[str, list[float]] = {label: [] for label in trees}
            for k in range(runs + 1):
                for label, tree in trees.items():
                    walls[label].append(
                        run(["-m", "capaman_nlp", *args, *out(f"{label}{k}")], tree)[0]
                    )
            for label, tree in trees.items():
                err = run(["-c", PROBE, *args, *out("probe")], tree)[1]
                seen = next((ln[6:] for ln in err.splitlines() if ln.startswith("HEAVY ")), "?")
                lines.append(
                    f"| `python -m capaman_nlp {' '.join(args)}` | {label} | "
                    f"{statistics.median(walls[label][1:]):.2f} | "
                    f"{seen if seen != '[]' else 'none'} |"
                )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", type=int, default=5, help="runs per measurement, median reported (default: 5)"
    )
    ap.add_argument(
        "--tree",
        type=Path,
        default=None,
        help="time another checkout's commands (its capaman_nlp/); print, do not write",
    )
    ap.add_argument(
        "--baseline",
        type=Path,
        default=None,
        help="also time this checkout's solve with figures in the same rounds (before / after)",
    )
    ap.add_argument(
        "--baseline-label",
        default="another version",
        help="what the baseline checkout is, for the text (e.g. a commit)",
    )
    args = ap.parse_args()
    tree = (args.tree or ROOT).resolve()
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    t0 = time.perf_counter()
    whole = whole_table(
        args.runs, tree, args.baseline.resolve() if args.baseline else None, args.baseline_label
    )
    trees = {"this": tree} | (
        {args.baseline_label: args.baseline.resolve()} if args.baseline else {}
    )
    imports = import_table(args.runs, trees)
    figs = figure_table(args.runs) if args.tree is None else []
    after = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    text = "\n".join(
        [
            "## Figures: a whole solve with figures against the same without",
            "",
            f"Produced by `{' '.join(['python benchmarks/bench_figures.py', *sys.argv[1:]])}` on "
            f"{platform.machine()}, CPython {platform.python_version()}, {os.cpu_count()} cores, "
            f"in {time.perf_counter() - t0:.0f} s"
            + (f" (`--baseline`: {args.baseline_label})" if args.baseline else "")
            + ". Machine load "
            f"(1/5/15 min) at the start: {load}; at the end: {after} (this script's own runs "
            "count: a solve with figures keeps both cores busy). Whole processes, the runs with "
            "and without figures alternating, medians; "
            f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', 'unset')}. The "
            "target of issue 24 is a ratio of at most 1.3. CPU: user + system time of the command "
            "and every process it waited for (the figures' process and its copy), a measure the "
            "other users' load touches less than the wall time.",
            "",
            *whole,
            "",
            "Each figure in one warm process (matplotlib imported and every figure drawn once "
            "before), built and saved as PNG, median of the runs: fresh, and from a figure "
            "`plot_worker.prepare` made ahead (what the figures' process does while the solve "
            "runs, when the solve lasts long enough).",
            "",
            *figs,
            "",
            "Imports: whole process, median, and which of the modules a command may not need it "
            "imported.",
            "",
            *imports,
        ]
    )
    if args.tree is None:
        publish("figures", text)
    else:
        print(text)


if __name__ == "__main__":
    main()
