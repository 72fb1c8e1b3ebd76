"""Tightening node bounds after a solve, where the fine grid found a limit left between
constraint points: only bounds change, never the graph, and IPOPT is warm-started again.
"""

from __future__ import annotations

import numpy as np

from ..records import Verification
from ..transcription import NLP
from .verify import UNIT_SUFFIX

__all__ = ["TIGHTENED", "tighten"]

#: The checks that tightening node bounds can fix: constraint group -> its key in
#: ``Verification.worst`` (per-leg excess, SI units).
TIGHTENED = {
    "torque": "torque_Nm",
    "stroke": "stroke_m",
    "velocity": "velocity_rad_s",
    "acceleration": "acceleration_rad_s2",
    **{k: f"{k}_{u}" for k, u in UNIT_SUFFIX.items()},
}


def tighten(nlp: NLP, ver: Verification, lbg: np.ndarray, ubg: np.ndarray) -> None:
    """Shrink the node bounds of the legs whose torque, stroke, rate, acceleration or motor
    quantity left its limit between nodes, by 1.5 times the excess plus 1e-6 of that leg's
    own scale (:mod:`~capaman_nlp.transcription.scaling`).
    """
    g = nlp.groups
    for group, key in TIGHTENED.items():
        if group not in g.entries:  # motor groups exist only with actuators
            continue
        excess = np.asarray(ver.worst[key]) / nlp.scales[group]
        sl = g.slice(group)
        N = g.entries[group][1][1]
        for i in range(3):
            if excess[i] > 0:
                d = 1.5 * excess[i] + 1e-6
                rows = slice(sl.start + i * N, sl.start + (i + 1) * N)
                lbg[rows] = np.where(np.isfinite(lbg[rows]), lbg[rows] + d, lbg[rows])
                ubg[rows] = np.where(np.isfinite(ubg[rows]), ubg[rows] - d, ubg[rows])
