"""One table of units (SI; degrees where problem files use them).

Every column header, axis label and sensitivity row takes its unit from here, so a
quantity is never labelled twice in two ways.
"""
from __future__ import annotations

#: Unit of each reported quantity.
QUANTITY_UNITS: dict[str, str] = {
    "f": "-", "E": "J", "Tt": "s", "J": "rad/s^3", "t": "s",
    "alpha": "rad", "dalpha": "rad/s", "ddalpha": "rad/s^2", "jerk": "rad/s^3",
    "tau": "N m", "power": "W", "P": "m", "s": "m",
}

#: Unit of each problem key (longest matching dotted prefix wins), as in problem files.
KEY_UNITS: dict[str, str] = {
    "masses": "kg", "geometry": "m", "platform_inertia": "kg m^2", "gravity": "m/s^2",
    "objective": "1", "limits.time": "s", "limits.alpha_deg": "deg", "limits.torque": "N m",
    "trajectory.initial_time": "s", "trajectory.start_deg": "deg", "trajectory.end_deg": "deg",
    "epsilon.jerk": "rad/s^3", "epsilon.time": "s",
}


def unit_of(key: str) -> str:
    """Unit of a dotted problem key, e.g. ``"limits.torque.0.1"`` -> ``"N m"`` ('' if none)."""
    best = max((k for k in KEY_UNITS if key == k or key.startswith(k + ".")), key=len, default="")
    return KEY_UNITS.get(best, "")


def quantity_label(name: str, symbol: str | None = None) -> str:
    """Axis or column label with its unit, e.g. ``quantity_label("E")`` -> ``"E [J]"``."""
    return f"{symbol or name} [{QUANTITY_UNITS[name]}]"
