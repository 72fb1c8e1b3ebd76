"""The limits that bind at an IPOPT solution, read from its multipliers."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..records import ActiveConstraint
from ..transcription import NLP

ACTIVE_TOL = 1e-7     # |multiplier| below which a constraint is reported inactive


def active_constraints(nlp: NLP, r: dict[str, Any], x: np.ndarray) -> list[ActiveConstraint]:
    """Limits binding at the solution with df*/d(limit) in SI units (-multiplier / scale).

    A positive ``df_dlimit`` means raising that limit value raises f* (typical of a lower
    bound); relaxing an upper bound by one unit lowers f* by ``-df_dlimit``.
    """
    out: list[ActiveConstraint] = []
    lam_x, lam_g = np.array(r["lam_x"]).ravel(), np.array(r["lam_g"]).ravel()
    b = nlp.blocks
    nfree = b.entries["cp"][1][1]
    lx = b.get(lam_x, "cp")
    for i in range(3):
        for j in range(nfree):
            lam = lx[i, j]
            if abs(lam) > ACTIVE_TOL:
                side = "hi" if lam > 0 else "lo"
                out.append(ActiveConstraint(
                    name=f"limits.alpha_deg.{i}.{'1' if side == 'hi' else '0'}", kind="crank_angle",
                    leg=i + 1, side=side, where=f"control point {j + 2}", multiplier=float(lam),
                    df_dlimit=float(-lam), unit="1/rad"))
    lam = float(lam_x[b.slice("Tt")][0])
    if abs(lam) > ACTIVE_TOL:
        side = "hi" if lam > 0 else "lo"
        out.append(ActiveConstraint(name=f"limits.time.{'1' if side == 'hi' else '0'}", kind="time",
                                    leg=None, side=side, where="Tt", multiplier=lam, df_dlimit=-lam,
                                    unit="1/s"))
    Tt = float(x[b.slice("Tt")][0])
    g = nlp.groups
    for group, key, unit in (("torque", "limits.torque", "1/(N m)"), ("stroke", "geometry.stroke", "1/m"),
                             ("reach", "reach", "1")):
        lam_blk = g.get(lam_g, group)
        scale = nlp.scales.get(group, 1.0)
        for i in range(lam_blk.shape[0]):
            for j in range(lam_blk.shape[1]):
                lam = float(lam_blk[i, j])
                if abs(lam) > ACTIVE_TOL:
                    side = "hi" if lam > 0 else "lo"
                    name = (f"{key}.{i}.{1 if side == 'hi' else 0}" if group == "torque"
                            else f"{key}.{1 if side == 'hi' else 0}" if group == "stroke" else key)
                    out.append(ActiveConstraint(name=name, kind=group, leg=i + 1, side=side,
                                                where=f"t = {nlp.points[j] * Tt:.4f} s", multiplier=lam,
                                                df_dlimit=-lam / scale, unit=unit))
    return out
