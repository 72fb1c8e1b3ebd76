"""Saturation: the controller's command turned into the torque the drives apply, and a log of
when it was clipped (docs/execution.md#saturation).

Per leg i and step, with the crank rate alpha_i' at the start of the step:

    tau_applied,i = clip(g_i tau_cmd,i, lo_i(alpha_i'), hi_i(alpha_i'))
    g_i = (N k_t)_real,i / (N k_t)_nominal,i        (1 without motors)

g (:func:`drive_gain`): with motors the command is a current, I = tau_cmd / (N k_t)_nominal,
which the real (perturbed) motor turns into (N k_t)_real I. lo, hi [N m]: the bounds of the
simulated machine's drives, :class:`.control.Saturation` (the torque limits and, with motors,
the current, motor-torque and voltage limits). :class:`SaturationLog` clips and keeps, per
leg over the whole run, the time saturated [s], the largest excess |g tau_cmd - tau_applied|
[N m] and the names of the limits that bound.
"""

from __future__ import annotations

import numpy as np

from ..problem import Problem
from .control import Saturation


def drive_gain(nominal: Problem, real: Problem) -> np.ndarray:
    """The drives' gain g (3,) [-]: the real drives' N k_t over the nominal ones'
    (ones without motors).
    """
    nom, drives = nominal.actuator_parameters, real.actuator_parameters
    if drives is None or nom is None:
        return np.ones(3)
    return (drives[:, 0] * drives[:, 4]) / (nom[:, 0] * nom[:, 4])


class SaturationLog:
    """Clips commands to ``bounds`` step by step (steps of ``h`` [s]) and logs it, per leg:
    ``saturated_s`` (3,) [s], ``excess`` (3,) [N m] the largest excess, ``limits`` the names
    (``torque``, ``current``, ``motor_torque``, ``voltage``) of the limits that bound.
    """

    def __init__(self, bounds: Saturation, h: float) -> None:
        self.bounds, self.h = bounds, h
        self.saturated_s, self.excess = np.zeros(3), np.zeros(3)
        self.limits: list[set[str]] = [set(), set(), set()]

    def clip(self, cmd: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """The applied torque (3,) [N m] for the command ``cmd`` (3,) [N m] (the drive's gain
        applied) at crank rates ``rate`` (3,) [rad/s]; a clipped leg is logged for one step.
        """
        lo, hi = self.bounds.bounds(rate)
        tau = np.minimum(np.maximum(cmd, lo), hi)
        over = np.abs(cmd - tau)
        if over.any():
            for i in np.nonzero(over)[0]:
                self.saturated_s[i] += self.h
                self.excess[i] = max(self.excess[i], over[i])
                self.limits[i].add(self.bounds.binding(rate, int(i), bool(cmd[i] > tau[i])))
        return tau

    def limit_names(self) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
        """Per leg, the names of the limits that bound, sorted."""
        return (
            tuple(sorted(self.limits[0])),
            tuple(sorted(self.limits[1])),
            tuple(sorted(self.limits[2])),
        )
