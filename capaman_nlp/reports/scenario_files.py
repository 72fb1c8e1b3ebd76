"""What a robust plan's result files add: the per-scenario table of ``summary.md`` and
the console's one-line account (``solution.json`` carries ``verification.scenarios``).
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from ..records import Solution

#: Words for objective.scenarios.
OBJECTIVE_WORDS = {
    "nominal": "the nominal machine's energy",
    "worst": "the worst energy over the scenarios",
    "mean": "the mean energy over the scenarios",
}


def changes_words(sol: Solution) -> dict[str, str]:
    """Scenario name -> the machine keys it changes, in words (``nominal``: none)."""
    sc = sol.problem.scenarios
    out = {"nominal": "(the problem as written)"}
    for entry in sc.entries if sc is not None else ():
        out[entry.name] = ", ".join(f"{k} = {v}" for k, v in entry.changes) or "(no change)"
    return out


def binding(sol: Solution) -> dict[str, list[str]]:
    """Scenario name -> the path limits binding on it (``limits.torque.1.1 at 4 points``)."""
    counts = Counter((c.scenario, c.name) for c in sol.active_constraints if c.scenario is not None)
    out: dict[str, list[str]] = {}
    for (name, limit), k in counts.items():
        out.setdefault(name, []).append(f"{limit} at {k} point{'s' if k > 1 else ''}")
    return out


def _peaks(values: list[float] | None) -> str:
    return "-" if not values else " / ".join(f"{v:.4g}" for v in values)


def scenario_lines(sol: Solution) -> list[str]:
    """summary.md's scenario section: one row per machine (empty without scenarios)."""
    checks: list[dict[str, Any]] = sol.verification.scenarios
    if not checks:
        return []
    words, binds = changes_words(sol), binding(sol)
    lines = [
        "## Scenarios",
        "",
        f"One plan for {len(checks)} machines; the objective takes "
        f"{OBJECTIVE_WORDS[sol.problem.objective.scenarios]}. "
        "Each machine is checked on the 1 kHz grid.",
        "",
        "| scenario | changes | E [J] | peak abs torque, legs 1/2/3 [N m] | peak abs current [A] | "
        "binding limits | fine-grid check |",
        "| :-- | :-- | --: | --: | --: | :-- | :-- |",
    ]
    for c in checks:
        check = "pass" if not c["violated"] else "violated: " + ", ".join(c["violated"])
        lines.append(
            f"| {c['name']} | {words.get(c['name'], '')} | {c['energy_J']:.4g} | "
            f"{_peaks(c['peak_torque_Nm'])} | {_peaks(c['peak_current_A'])} | "
            f"{'; '.join(binds.get(c['name'], [])) or 'none'} | {check} |"
        )
    return lines + [""]


def scenario_summary(sol: Solution) -> str | None:
    """The console's line: how many machines, which fail, which bind (None without scenarios)."""
    checks = sol.verification.scenarios
    if not checks:
        return None
    failed = [c["name"] for c in checks if c["violated"]]
    binds = binding(sol)
    tail = f"; limits bind on {', '.join(binds)}" if binds else "; no path limit binds"
    verdict = f"violated on {', '.join(failed)}" if failed else "all pass the 1 kHz check"
    return f"scenarios: {len(checks)} machines, {verdict}{tail}"
