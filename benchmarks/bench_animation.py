"""What motion.gif costs a user: whole ``export --format gif`` and ``solve --animate``
processes of the default plan against the 3 s target of issue 24.

Run: ``python benchmarks/bench_animation.py [--runs 5] [--baseline DIR [--baseline-label
L]]``; writes the "animation" section of ``results/benchmarks.md`` (and only it).

1. Whole processes, run from the checkout (so that ``-m capaman_nlp`` is its package), one
   after another in each round (load that comes and goes weighs on all), one untimed round
   first, the median wall and CPU time of each over ``--runs`` rounds, against the target
   of at most 3 s (met, or by how much not):
   ``export --format gif PLAN`` of the default plan (``solve --start initial --no-plots``
   of the default problem, made once by this checkout), ``solve --start initial
   --animate`` (with the figures, as typed), ``solve --start initial --no-plots
   --animate``, and for reference ``solve --start initial`` and ``--no-plots`` without
   the GIF; with ``--baseline``, another checkout's three GIF commands in the same rounds.
2. The GIF the export wrote: frames, ms a frame, the stated slow motion, the playback.
3. Where the time of one export goes, in fresh processes of each checkout (median): the
   package and the result, matplotlib and Pillow, ``animate`` (the frames and the GIF).
"""

from __future__ import annotations

import argparse
import json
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

TARGET = 3.0  # s, whole process (issue 24)
GIF_COMMANDS = ("export --format gif", "solve --animate", "solve --no-plots --animate")
REFERENCE = ("solve (figures, no GIF)", "solve --no-plots")
#: A fresh process that times the stages of one export of the GIF of argv[1] (a result)
#: to argv[2], in any checkout (``animate`` draws the frames and writes the GIF in each).
STAGES = """
import json, sys, time
t0 = time.perf_counter()
from pathlib import Path
from capaman_nlp.reports.loading import load_solution
sol = load_solution(Path(sys.argv[1]))
t1 = time.perf_counter()
from capaman_nlp.reports.animation import animate
from capaman_nlp.reports.style import use_style
use_style()
import matplotlib.backends.backend_agg, matplotlib.figure, mpl_toolkits.mplot3d, PIL.Image
t2 = time.perf_counter()
animate(sol, Path(sys.argv[2]))
t3 = time.perf_counter()
print(json.dumps([t1 - t0, t2 - t1, t3 - t2]))
"""
STAGE_NAMES = (
    "import the package, load the result",
    "import matplotlib (Agg, Figure, mplot3d) and Pillow",
    "`animate`: draw the frames, write the GIF",
)


def cpu_of_children() -> float:
    """User + system time [s] of the processes this one waited for, and theirs."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(args: list[str], tree: Path) -> tuple[float, float, str]:
    """(wall time [s], CPU time [s] of it and the processes it waited for, stdout) of
    ``python ARGS`` run in ``tree``.
    """
    cpu, t = cpu_of_children(), time.perf_counter()
    r = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=tree)
    wall, cpu = time.perf_counter() - t, cpu_of_children() - cpu
    if r.returncode not in (0, 3):
        raise RuntimeError(f"{args} exited {r.returncode}: {r.stderr[-800:]}")
    return wall, cpu, r.stdout


def command(name: str, plan: Path, out: Path) -> list[str]:
    """The arguments of ``python`` for the command ``name`` writing to ``out``."""
    solve = ["-m", "capaman_nlp", "solve", "--start", "initial", "--quiet", "--out", str(out)]
    return {
        "export --format gif": [
            "-m",
            "capaman_nlp",
            "export",
            "--format",
            "gif",
            str(plan),
            "--out",
            str(out),
        ],
        "solve --animate": [*solve, "--animate"],
        "solve --no-plots --animate": [*solve, "--no-plots", "--animate"],
        "solve (figures, no GIF)": solve,
        "solve --no-plots": [*solve, "--no-plots"],
    }[name]


def verdict(wall: float) -> str:
    """Met, or by how much the wall time misses :data:`TARGET`."""
    if wall <= TARGET:
        return f"met ({TARGET - wall:.2f} s to spare)"
    return f"not met: {wall - TARGET:.2f} s over ({100 * (wall / TARGET - 1):.0f} %)"


def rounds(
    runs: int, plan: Path, tmp: Path, trees: dict[str, tuple[Path, tuple[str, ...]]]
) -> dict[tuple[str, str], list[list[float]]]:
    """[wall times, CPU times] of every (checkout, command) of ``trees``, over ``runs``
    rounds after one untimed one; each GIF command's folder must hold motion.gif.
    """
    out: dict[tuple[str, str], list[list[float]]] = {
        (label, name): [[], []] for label, (_, names) in trees.items() for name in names
    }
    for k in range(runs + 1):
        for label, (tree, names) in trees.items():
            for name in names:
                folder = tmp / f"run-{k}"
                wall, cpu, _ = run(command(name, plan, folder), tree)
                if ("gif" in name or "animate" in name) and not (folder / "motion.gif").exists():
                    raise RuntimeError(f"{label} {name}: no motion.gif was written")
                if k:
                    out[label, name][0].append(wall)
                    out[label, name][1].append(cpu)
                shutil.rmtree(folder)
        print(f"round {k} of {runs} done", flush=True)
    return out


def gif_facts(plan: Path, gif: Path) -> str:
    """What the user gets: frames, ms a frame, the stated slow motion and the playback."""
    from PIL import Image

    from capaman_nlp.reports.animation import slow_motion
    from capaman_nlp.reports.loading import load_solution

    sol = load_solution(plan)
    T = max(sol.problem.initial_path.total, sol.travel_time)
    im = Image.open(gif)
    n, slow, ms = getattr(im, "n_frames", 1), slow_motion(T), im.info["duration"]
    return (
        f"The GIF (`export --format gif` of this checkout): {n} frames of {ms} ms, "
        f"{im.size[0]}x{im.size[1]} px, {gif.stat().st_size / 1e3:.0f} kB, the whole of the "
        f"longer motion ({T:.3f} s: the plan {sol.travel_time:.3f} s, the initial trajectory "
        f"{sol.problem.initial_path.total:.3f} s) in slow motion x{slow}, stated in every "
        f"frame's caption: {n * ms / 1e3:.1f} s of playback."
    )


def stage_table(runs: int, plan: Path, tmp: Path, trees: dict[str, Path]) -> list[str]:
    """Median time of each stage of one export, in fresh processes of each checkout of
    ``trees`` (alternating).
    """
    rows: dict[str, list[list[float]]] = {label: [] for label in trees}
    for k in range(runs + 1):
        for label, tree in trees.items():
            _, _, out = run(["-c", STAGES, str(plan), str(tmp / f"stage-{k}.gif")], tree)
            if k:
                rows[label].append(json.loads(out.strip().splitlines()[-1]))
    med = statistics.median
    lines = [
        "| stage | " + " | ".join(f"{label}: wall [s], median" for label in trees) + " |",
        "| :-- |" + " --: |" * len(trees),
    ]
    for j, name in enumerate(STAGE_NAMES):
        lines.append(
            f"| {name} | " + " | ".join(f"{med(r[j] for r in rows[lb]):.3f}" for lb in trees) + " |"
        )
    lines.append(
        "| all three (without the interpreter's start and the CLI) | "
        + " | ".join(f"{med(sum(r) for r in rows[lb]):.3f}" for lb in trees)
        + " |"
    )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs", type=int, default=5, help="runs per measurement, median reported (default: 5)"
    )
    ap.add_argument(
        "--baseline",
        type=Path,
        default=None,
        help="also time this checkout's GIF commands in the same rounds (before / after)",
    )
    ap.add_argument(
        "--baseline-label",
        default="another version",
        help="what the baseline checkout is, for the text (e.g. a commit)",
    )
    args = ap.parse_args()
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    t0 = time.perf_counter()
    trees: dict[str, tuple[Path, tuple[str, ...]]] = {"this": (ROOT, GIF_COMMANDS + REFERENCE)}
    if args.baseline is not None:
        trees[args.baseline_label] = (args.baseline.resolve(), GIF_COMMANDS)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        plan = tmp / "plan"
        run(command("solve --no-plots", plan, plan), ROOT)
        times = rounds(args.runs, plan, tmp, trees)
        run(command("export --format gif", plan, tmp / "gif"), ROOT)
        facts = gif_facts(plan, tmp / "gif" / "motion.gif")
        stages = stage_table(args.runs, plan, tmp, {lb: tree for lb, (tree, _) in trees.items()})
    after = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    med = statistics.median
    table = [
        f"| command | checkout | wall [s], median (min-max) | target <= {TARGET:g} s | "
        "CPU [s], median |",
        "| :-- | :-- | --: | :-- | --: |",
    ]
    for name in GIF_COMMANDS + REFERENCE:
        for label in trees:
            if (label, name) not in times:
                continue
            walls, cpus = times[label, name]
            target = verdict(med(walls)) if name in GIF_COMMANDS else "(reference)"
            table.append(
                f"| `{name}` | {label} | {med(walls):.2f} ({min(walls):.2f}-{max(walls):.2f}) | "
                f"{target} | {med(cpus):.2f} |"
            )
    text = "\n".join(
        [
            "## Animation: motion.gif, whole processes against 3 s",
            "",
            f"Produced by `{' '.join(['python benchmarks/bench_animation.py', *sys.argv[1:]])}` "
            f"on {platform.machine()}, CPython {platform.python_version()}, {os.cpu_count()} "
            f"cores, in {time.perf_counter() - t0:.0f} s"
            + (f" (`--baseline`: {args.baseline_label})" if args.baseline else "")
            + f". Machine load (1/5/15 min) at the start: {load}; at the end: {after} (this "
            "script's own runs count). The default plan: `solve --start initial` of the "
            "default problem and model; the export reads it from a folder `solve --start "
            "initial --no-plots` wrote. Whole processes (`python -m capaman_nlp ...`), the "
            "commands one after another in each round after one untimed round, medians of "
            f"{args.runs}; PYTHONDONTWRITEBYTECODE="
            f"{os.environ.get('PYTHONDONTWRITEBYTECODE', 'unset')}. The target of issue 24: "
            f"at most {TARGET:g} s. CPU: user + system time of the command and every process "
            "it waited for (the figures' process and its copy).",
            "",
            *table,
            "",
            facts,
            "",
            "Where one export's time goes, stage by stage in fresh processes of each checkout, "
            f"alternating (median of {args.runs}):",
            "",
            *stages,
        ]
    )
    publish("animation", text)


if __name__ == "__main__":
    main()
