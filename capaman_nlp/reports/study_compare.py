"""How the plans of a study differ from the first plan of the same move: the section of
summary.md that compares trajectories, not only their scores (e.g. mechanical vs electrical
energy). Points that sweep the move itself (``trajectory.*`` keys) are compared within
their own move.

The crank angles are compared at equal normalised time u = t / Tt (200 samples), so a
plan that is the same path run faster differs only in Tt.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..model.bspline import ClampedBSpline

SAMPLES = 201


def _angles(
    row: dict[str, Any], u: np.ndarray, degree: int, bases: dict[int, np.ndarray] | None = None
) -> np.ndarray:
    """(3, len(u)) crank angles [rad] at normalised times u; a task's segments one after
    another, each at its own u. ``bases``: the basis matrices (n, len(u)) already made, by n
    (filled here; one per number of control points, not one per plan).
    """
    cp = np.asarray(row["control_points_rad"], dtype=float)
    segments = cp if cp.ndim == 3 else cp[None]
    n = segments.shape[2]
    bases = {} if bases is None else bases
    if n not in bases:
        bases[n] = ClampedBSpline(n, degree).basis_matrix(u).T
    return np.hstack([c @ bases[n] for c in segments])


def _move(row: dict[str, Any]) -> str:
    """The swept ``trajectory.*`` values of a point: plans of one move share it."""
    return repr(sorted((k, v) for k, v in row["point"].items() if k.startswith("trajectory.")))


def plans_compared(rows: Sequence[dict[str, Any]], degree: int = 3) -> list[str]:
    """Markdown lines: per verified point, Tt, E as its objective counts it, the motor
    columns where there are motors, and the largest crank-angle difference [deg] from the
    plan of the first verified point of the same move, at equal u; empty for fewer than
    two such points.
    """
    ok = [r for r in rows if r.get("ok") and r.get("control_points_rad")]
    if len(ok) < 2:
        return []
    u = np.linspace(0.0, 1.0, SAMPLES)
    firsts: dict[str, dict[str, Any]] = {}
    for r in ok:
        firsts.setdefault(_move(r), r)
    motors = "E_supply" in ok[0]
    head = "| # | point | Tt [s] | E [J] | compared with # | max abs d alpha [deg] | leg |"
    rule = "| --: | :-- | --: | --: | --: | --: | --: |"
    if motors:
        head += " E_supply [J] | E_mech_abs [J] | I_peak [A] |"
        rule += " --: | --: | --: |"
    lines = [
        "## Plans compared",
        "",
        "Crank angles at equal normalised time u = t/Tt; E_supply is every plan's net energy from "
        "the supply, whatever its objective counted, so plans made for different energies compare.",
        "",
        head,
        rule,
    ]
    bases: dict[int, np.ndarray] = {}
    angles = {id(r): _angles(r, u, degree, bases) for r in ok}  # each plan's once
    for r in ok:
        first = firsts[_move(r)]
        d = np.degrees(np.abs(angles[id(r)] - angles[id(first)]).max(axis=1))
        point = ", ".join(f"{k}={v}" for k, v in r["point"].items())
        line = (
            f"| {r['index']} | {point} | {r['Tt']:.4f} | {r['E']:.4g} | {first['index']} | "
            f"{d.max():.3f} | {int(d.argmax()) + 1} |"
        )
        if motors:
            line += f" {r['E_supply']:.5g} | {r['E_mech_abs']:.5g} | {r['I_peak']:.4g} |"
        lines.append(line)
    return lines + [""]
