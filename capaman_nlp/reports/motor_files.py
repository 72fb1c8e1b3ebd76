"""What a plan asks of its motors: trajectory.csv columns, the energy split of summary.md
and the current/voltage figure (only for problems with an ``actuators`` section).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..model.sampling import Samples
from ..records import Solution, Verification
from ..units import QUANTITY_UNITS, quantity_label
from .style import LEG_COLORS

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
MOTOR_CHECKS = {"current_A": "motor current [A]", "voltage_V": "motor voltage [V]",
                "motor_torque_Nm": "motor torque, motor shaft [N m]"}


def motor_check_rows(v: Verification) -> list[str]:
    """Rows of the verification table: excess over each motor limit, and the peak."""
    return [f"| {label} (peak {v.motor_peaks.get(k, float('nan')):.4g}) | {v.motors[k]:.3g} |"
            for k, label in MOTOR_CHECKS.items() if k in v.motors]


def energy_split_lines(sol: Solution) -> list[str]:
    """summary.md's energy section: where the electrical energy goes (fine grid, exact
    Coulomb sign), and the balance that checks it.
    """
    split = sol.verification.energy_split
    act = sol.problem.actuators
    if split is None or act is None:
        return []
    regen = "none" if act.regeneration == "none" else ", ".join(f"{e:g}" for e in act.efficiency)
    rows = [("drawn from the supply, integral of max(P, 0)", split["drawn"]),
            ("mechanical work of the crank torques", split["mechanical"]),
            ("rotor kinetic energy (change)", split["rotor"]),
            ("viscous friction loss", split["viscous"]), ("Coulomb friction loss", split["coulomb"]),
            ("copper loss R I^2", split["copper"]), ("braking, integral of max(-P, 0)", split["braking"]),
            (f"regenerated (eta = {regen})", split["regenerated"]),
            ("braking burnt in the drives", split["dissipated_braking"]),
            ("**net from the supply** (drawn - regenerated)", split["supply"])]
    parts = sum(split[k] for k in ("mechanical", "rotor", "viscous", "coulomb", "copper"))
    return ["## Electrical energy (1 kHz grid, exact Coulomb sign)", "", "| part | energy [J] |", "| :-- | --: |",
            *[f"| {name} | {value:.6g} |" for name, value in rows], "",
            f"Balance: drawn - braking = {split['drawn'] - split['braking']:.6g} J = sum of mechanical, rotor, "
            f"friction and copper parts = {parts:.6g} J.", ""]


def motor_figure(data: dict[str, Any]) -> Any:
    """Current and voltage per leg over time: the initial trajectory's (with motors), the
    plan's, the current and voltage limits (labelled), the waypoints; a matplotlib Figure.
    """
    from .figures import limit_lines, marks, new_figure
    from .style import INITIAL, legend_room

    motor, t, lim = data["motor"], data["optimal"]["t"], data["motor_limits"]
    ini, t0 = data.get("motor_initial"), data["initial"]["t"]
    fig = new_figure(8.0, 6.8)
    axes = fig.subplots(3, 2, sharex=True)
    for i in range(3):
        for j, (key, name) in enumerate((("current", "I"), ("voltage", "U"))):
            ax = axes[i, j]
            peak = float(np.abs(motor[key][i]).max())
            if ini is not None:
                ax.plot(t0, ini[key][i], **INITIAL, label="initial")
                peak = max(peak, float(np.abs(ini[key][i]).max()))
            ax.plot(t, motor[key][i], color=LEG_COLORS[i], lw=1.6, label=data["label"])
            v = float(lim[key][i])
            limit_lines(ax, [-v, v], peak, key, QUANTITY_UNITS[name])
            marks(ax, data)
            ax.set_ylabel(quantity_label(name, f"{name}_{i + 1}"))
    axes[0, 0].set_title("Motor current")
    axes[0, 1].set_title("Motor voltage")
    for ax in axes[-1]:
        ax.set_xlabel(quantity_label("t"))
    fig.suptitle(f"Motors, {data['label']}, {data['title']}", fontsize=10)
    return legend_room(fig, axes.ravel(), 3, left=0.1, right=0.98, top=0.91, hspace=0.12, wspace=0.32)
