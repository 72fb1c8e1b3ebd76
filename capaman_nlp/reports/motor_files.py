"""What a plan asks of its motors: trajectory.csv columns, the energy split of summary.md
and the current/voltage figure (only for problems with an ``actuators`` section).
"""

from __future__ import annotations

import numpy as np

from ..model.sampling import Samples
from ..records import Solution, Verification
from ..units import QUANTITY_UNITS

#: trajectory.csv columns per leg: Samples.motor key -> column name.
MOTOR_COLUMNS = {"motor_torque": "tau_m", "current": "I", "voltage": "U", "power": "P_el"}


def motor_columns(S: Samples) -> tuple[list[np.ndarray], list[str]]:
    """Columns (and headers with units) of motor torque, current, voltage and electrical
    power per leg; none without an actuator model.
    """
    if S.motor is None:
        return [], []
    cols, names = [], []
    for key, name in MOTOR_COLUMNS.items():
        for i in range(3):
            cols.append(S.motor[key][i])
            names.append(f"{name}_{i + 1} [{QUANTITY_UNITS[name]}]")
    return cols, names


#: Verification.motors keys and their rows in summary.md's verification table.
MOTOR_CHECKS = {
    "current_A": "motor current [A]",
    "voltage_V": "motor voltage [V]",
    "motor_torque_Nm": "motor torque, motor shaft [N m]",
}


def motor_check_rows(v: Verification) -> list[str]:
    """Rows of the verification table: excess over each motor limit, and the peak."""
    return [
        f"| {label} (peak {v.motor_peaks.get(k, float('nan')):.4g}) | {v.motors[k]:.3g} |"
        for k, label in MOTOR_CHECKS.items()
        if k in v.motors
    ]


def energy_split_lines(sol: Solution) -> list[str]:
    """summary.md's energy section: where the electrical energy goes (fine grid, exact
    Coulomb sign), and the balance that checks it.
    """
    split = sol.verification.energy_split
    act = sol.problem.actuators
    if split is None or act is None:
        return []
    regen = "none" if act.regeneration == "none" else ", ".join(f"{e:g}" for e in act.efficiency)
    rows = [
        ("drawn from the supply, integral of max(P, 0)", split["drawn"]),
        ("mechanical work of the crank torques", split["mechanical"]),
        ("rotor kinetic energy (change)", split["rotor"]),
        ("viscous friction loss", split["viscous"]),
        ("Coulomb friction loss", split["coulomb"]),
        ("copper loss R I^2", split["copper"]),
        ("braking, integral of max(-P, 0)", split["braking"]),
        (f"regenerated (eta = {regen})", split["regenerated"]),
        ("braking burnt in the drives", split["dissipated_braking"]),
        ("**net from the supply** (drawn - regenerated)", split["supply"]),
    ]
    parts = sum(split[k] for k in ("mechanical", "rotor", "viscous", "coulomb", "copper"))
    return [
        "## Electrical energy (1 kHz grid, exact Coulomb sign)",
        "",
        "| part | energy [J] |",
        "| :-- | --: |",
        *[f"| {name} | {value:.6g} |" for name, value in rows],
        "",
        f"Balance: drawn - braking = {split['drawn'] - split['braking']:.6g} J = sum of "
        f"mechanical, rotor, friction and copper parts = {parts:.6g} J.",
        "",
    ]
