"""Regenerate the figure gallery of docs/gallery.md: one example of every figure.

    python benchmarks/gallery.py [--out docs/gallery] [--dpi 60]

Solves the prototype (GA start, no motors), the prototype with motors, the pick-and-place
task and the minimum-time problem, runs the motors_energy study (8 points, two energy
definitions, list-valued keys) and a sensitivity of the prototype, and writes the figures
at a reduced resolution (the solve itself writes them at 150 dpi) so that the committed
images stay small (about 1-2 MB in all).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from capaman_nlp import load_problem, sensitivity, solve, sweep
from capaman_nlp.reports.figures import figure_data, figures
from capaman_nlp.reports.sensitivity_files import sensitivity_figure
from capaman_nlp.reports.study_files import param_figure, pareto_figure, swept_keys
from capaman_nlp.reports.style import use_style
from capaman_nlp.studies.study import load_study

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"

#: gallery name prefix, problem file, figures to keep
SOLVES = [
    (
        "plain",
        "capaman_prototype.yaml",
        ("torques", "path", "angles", "jerk", "motion", "ga_history"),
    ),
    ("motors", "capaman_prototype_motors.yaml", ("motors",)),
    ("task", "pick_and_place.yaml", ("torques", "path", "angles", "jerk", "motion")),
    ("min_time", "min_time.yaml", ("motion", "torques")),
]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "gallery")
    ap.add_argument(
        "--dpi", type=float, default=60.0, help="resolution of the gallery images [dpi]"
    )
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    use_style()
    written: list[Path] = []

    def save(fig: object, name: str) -> None:
        path = args.out / f"{name}.png"
        fig.savefig(path, dpi=args.dpi)  # type: ignore[attr-defined]
        written.append(path)

    for prefix, problem, keep in SOLVES:
        t = time.perf_counter()
        sol = solve(load_problem(PROBLEMS / problem))
        print(f"{problem}: {sol.status.value} in {time.perf_counter() - t:.1f} s")
        for name, fig in figures(figure_data(sol)).items():
            if name.removesuffix(".png") in keep:
                save(fig, f"{prefix}_{name.removesuffix('.png')}")

    study_file = PROBLEMS / "studies" / "motors_energy.yaml"
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        rows = sweep(study_file, out=Path(tmp) / "study", plots=False)
    study = load_study(study_file)
    print(f"{study['name']}: {len(rows)} points in {time.perf_counter() - t:.1f} s")
    data = {
        "study": {
            "name": study["name"],
            "model": study["model"],
            "energy": study["problem"].get("objective", {}).get("energy", "absolute"),
        },
        "rows": [dict(r) for r in rows if r.get("ok")],
        "infeasible": sum(1 for r in rows if not r.get("ok")),
    }
    save(pareto_figure(data), "study_pareto")
    for key in swept_keys(data["rows"]):
        save(param_figure(data, key), f"study_param_{key}")

    t = time.perf_counter()
    sol, sens = sensitivity(load_problem(PROBLEMS / "capaman_prototype.yaml"), metrics=False)
    print(f"sensitivity: {len(sens)} parameters in {time.perf_counter() - t:.1f} s")
    save(sensitivity_figure(sol, sens), "sensitivity")

    total = sum(p.stat().st_size for p in written)
    print(f"{len(written)} images, {total / 1e6:.2f} MB in {args.out}")


if __name__ == "__main__":
    main()
