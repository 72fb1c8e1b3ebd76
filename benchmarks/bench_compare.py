"""Ours against the alternatives, and how the solve scales (issue: reproduce and benchmark).

Run: ``python benchmarks/bench_compare.py [--runs 3] [--out results/benchmarks.md]``
(needs the ``bench`` extra). On the paper's four cases, whole-process wall times
(median of --runs) of:

  (a) the GA alone, the paper's method: ``solve --solver ga`` (GAOT's 80 x 100);
      and once with a 20x budget (2000 generations), to see how far the GA gets;
  (b) SciPy SLSQP with finite-difference gradients on the same objective and
      constraints (``slsqp_cli.py``);
  (c) ours from the initial trajectory: ``solve --start initial``;
  (d) ours with the GA seed: ``solve --start ga``;

with the f reached, the largest limit violation on the 1 kHz grid and the number of
function evaluations; ratios against (c). Runs (a), (c), (d) with ``--no-plots`` so that
every process does the same work (solve + verify + JSON/CSV), and (c) once more with
figures. Then the solve time against the number of control points (6 to 20) and of
Gauss nodes per span, as a table and a log-log plot (``results/benchmark_scaling.png``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from common import CASES, ROOT, kept_sections, timed_process  # noqa: E402,F401


def ours(problem: Path, model: str, tmp: str, *extra: str) -> dict:
    out = f"{tmp}/run"
    wall, _ = timed_process(
        [
            sys.executable,
            "-m",
            "capaman_nlp",
            "solve",
            "--problem",
            str(problem),
            "--model",
            model,
            "--out",
            out,
            "--quiet",
            *extra,
        ]
    )
    d = json.loads(Path(f"{out}/solution.json").read_text())
    v = d["verification"]
    evals = d["ga"]["evaluations"] if "ga" in d else 0
    if d["solver"]["name"] == "ipopt":
        evals += d["solver"]["iterations"] + 1
    return {
        "wall": wall,
        "f": d["optimal"]["f"],
        "viol": max(v["alpha_rad"], v["stroke_m"], v["torque_Nm"]),
        "evals": evals,
        "ok": d["ok"],
    }


def slsqp(problem: Path, model: str) -> dict:
    wall, out = timed_process(
        [sys.executable, str(ROOT / "benchmarks" / "slsqp_cli.py"), str(problem), model]
    )
    d = json.loads(out)
    return {
        "wall": wall,
        "f": d["f"],
        "viol": d["max_violation"],
        "evals": d["evaluations"],
        "ok": d["success"] and not d["violated"],
    }


def compare(runs: int) -> list[str]:
    med = statistics.median
    lines = [
        f"## Ours against the alternatives (whole-process wall time, median of {runs} runs)",
        "",
        "Evaluations: GA individuals evaluated; SLSQP objective + constraint calls (each a "
        "full trajectory); IPOPT iterations + 1 (each one f, g and Jacobian evaluation).",
        "",
        "| case | method | f | max violation | evaluations | wall [s] | wall / (c) |",
        "| :-- | :-- | --: | --: | --: | --: | --: |",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for name, model in CASES:
            problem = ROOT / "problems" / f"{name}.yaml"
            res = {
                "(a) GA alone (GAOT 80 x 100)": [
                    ours(problem, model, tmp, "--solver", "ga", "--no-plots") for _ in range(runs)
                ],
                "(b) SLSQP, FD gradients": [slsqp(problem, model) for _ in range(runs)],
                "(c) ours, from the initial trajectory": [
                    ours(problem, model, tmp, "--start", "initial", "--no-plots")
                    for _ in range(runs)
                ],
                "(c') ours, from the initial trajectory, with figures": [
                    ours(problem, model, tmp, "--start", "initial") for _ in range(runs)
                ],
                "(d) ours, GA seed": [
                    ours(problem, model, tmp, "--start", "ga", "--no-plots") for _ in range(runs)
                ],
                "(a'') GA alone, 2000 generations": [
                    ours(
                        problem,
                        model,
                        tmp,
                        "--solver",
                        "ga",
                        "--no-plots",
                        "--ga-generations",
                        "2000",
                    )
                ],
            }
            base = med(r["wall"] for r in res["(c) ours, from the initial trajectory"])
            for label, rs in res.items():
                w = med(r["wall"] for r in rs)
                r0 = rs[0]
                lines.append(
                    f"| {name} / {model} | {label} | {r0['f']:.4f} | {r0['viol']:.2g} | "
                    f"{r0['evals']} | {w:.2f} | {w / base:.2f} |"
                )
    return lines


def scaling(runs: int) -> list[str]:
    from capaman_nlp import load_problem
    from capaman_nlp.planning import Planner

    med = statistics.median
    pr = load_problem(ROOT / "problems" / "capaman_prototype.yaml")
    rows = []
    for n in (7, 8, 10, 12, 16, 20):  # 7: the fewest with smooth ends
        for nps in (2, 3, 5, 8, 12) if n == 8 else (5,):
            q = pr.replace({"trajectory.control_points": n, "transcription.nodes_per_span": nps})
            b, s, it, f = [], [], [], None
            for _ in range(runs):
                pl = Planner(q, "complete")
                sol = pl.solve()
                b.append(pl.build_time)
                s.append(sol.solver.solve_time_s)
                it.append(sol.solver.iterations)
                f = sol.optimal.f
            rows.append((n, nps, pl.nlp.x.shape[0], med(b), med(s), med(it), f, sol.status))
    lines = [
        "## Scaling (prototype, complete model, from the initial trajectory, in-process, "
        f"median of {runs})",
        "",
        "| control points n | nodes per span | variables | build [s] | solve [s] | iterations | f* "
        "| status |",
        "| --: | --: | --: | --: | --: | --: | --: | :-- |",
    ]
    for n, nps, nvar, b, s, it, f, st in rows:
        lines.append(f"| {n} | {nps} | {nvar} | {b:.3f} | {s:.3f} | {it:.0f} | {f:.4f} | {st} |")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    cp = [r for r in rows if r[1] == 5]
    ax.loglog(
        [r[0] for r in cp], [r[4] for r in cp], "o-", label="vs control points (5 nodes per span)"
    )
    nd = [r for r in rows if r[0] == 8]
    ax.loglog(
        [r[1] * (r[0] - 3) for r in nd],
        [r[4] for r in nd],
        "s--",
        label="vs quadrature nodes (n = 8)",
    )
    ax.set_xlabel("control points per angle, or quadrature nodes in all [-]")
    ax.set_ylabel("IPOPT solve time [s]")
    ax.set_title("Solve time, prototype, complete model", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.savefig(ROOT / "results" / "benchmark_scaling.png", dpi=100)
    return lines + ["", "![scaling](benchmark_scaling.png)"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "results" / "benchmarks.md"))
    args = ap.parse_args()
    import platform

    head = [
        "# Benchmarks",
        "",
        f"Produced by `python benchmarks/bench_compare.py --runs {args.runs}` on "
        f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
        "2 cores.",
        "",
    ]
    text = "\n".join(head + compare(args.runs) + [""] + scaling(args.runs)) + "\n"
    kept = kept_sections(Path(args.out), "compare")  # e.g. bench_min_time.py's section
    Path(args.out).write_text(text + ("\n" + kept if kept else ""))
    print(text)


if __name__ == "__main__":
    main()
