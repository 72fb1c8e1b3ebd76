"""Verification of a robust plan: the fine-grid check of :mod:`.verify` on every machine.

A plan of a problem with scenarios holds only if it holds on each of them: every limit
and end condition is checked on the 1 kHz grid through each machine's own graphs, and
each machine's E there is compared with the NLP's quadrature of that machine. The
combined record is the nominal machine's, with ``violated`` gathering every machine's
failures, ``worst`` the largest per-leg excess over the machines (what tightening the
node bounds needs: the rows of every machine are tightened by it) and ``scenarios`` one
:class:`~capaman_nlp.records.ScenarioCheck` per machine.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.sampling import RATE
from ..problem import Problem
from ..records import ScenarioCheck, Verification
from .verify import verify

__all__ = ["verify_machines"]


def _record(name: str, v: Verification) -> ScenarioCheck:
    return ScenarioCheck(
        name=name,
        energy_J=v.energy_fine_grid_J,
        energy_quadrature_J=v.energy_quadrature_J,
        peak_torque_Nm=list(v.peak_torque_Nm),
        peak_current_A=list(v.peak_current_A) or None,
        violated=list(v.violated),
        worst={k: list(w) for k, w in v.worst.items()},
    )


def verify_machines(
    problem: Problem,
    model: str,
    control_points: np.ndarray,
    travel_time: Any,
    energies: Any,
    rate: float = RATE,
) -> Verification:
    """Check the plan on every machine of ``problem`` (``problem.machines``); ``energies``
    (K,) [J] are the NLP's quadrature energies of the machines, in the same order. For a
    problem without scenarios this is :func:`.verify.verify`.
    """
    e = np.atleast_1d(np.asarray(energies, dtype=float)).ravel()
    checks = [
        (name, verify(m, model, control_points, travel_time, float(ek), rate))
        for (name, m), ek in zip(problem.machines, e)
    ]
    v = checks[0][1]
    if len(checks) == 1:
        return v
    v.scenarios = [_record(name, c).to_dict() for name, c in checks]
    v.violated = list(dict.fromkeys(k for _, c in checks for k in c.violated))
    v.worst = {k: np.max([c.worst[k] for _, c in checks], axis=0).tolist() for k in v.worst}
    return v
