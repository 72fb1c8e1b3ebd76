"""One table of units (SI; degrees where problem files use them).

Every column header, axis label and sensitivity row takes its unit from here, so a
quantity is never labelled twice in two ways.
"""

from __future__ import annotations

#: Unit of each reported quantity.
QUANTITY_UNITS: dict[str, str] = {
    "f": "-",
    "E": "J",
    "Tt": "s",
    "J": "rad/s^3",
    "t": "s",
    "alpha": "rad",
    "dalpha": "rad/s",
    "ddalpha": "rad/s^2",
    "jerk": "rad/s^3",
    "tau": "N m",
    "power": "W",
    "P": "m",
    "s": "m",
    "tau_m": "N m",
    "I": "A",
    "U": "V",
    "P_el": "W",
}

#: Unit of each problem key (longest matching dotted prefix wins), as in problem files.
KEY_UNITS: dict[str, str] = {
    "masses": "kg",
    "geometry": "m",
    "platform_inertia": "kg m^2",
    "gravity": "m/s^2",
    "objective": "1",
    "limits.time": "s",
    "limits.alpha_deg": "deg",
    "limits.torque": "N m",
    "trajectory.initial_time": "s",
    "trajectory.start_deg": "deg",
    "trajectory.end_deg": "deg",
    "trajectory.start_m": "m",
    "trajectory.end_m": "m",
    "epsilon.jerk": "rad/s^3",
    "epsilon.time": "s",
    "actuators.gear_ratio": "1",
    "actuators.rotor_inertia": "kg m^2",
    "actuators.viscous": "N m s/rad",
    "actuators.coulomb": "N m",
    "actuators.torque_constant": "N m/A",
    "actuators.resistance": "Ohm",
    "actuators.regeneration": "1",
    "actuators.coulomb_smoothing": "rad/s",
    "actuators.limits.current": "A",
    "actuators.limits.voltage": "V",
    "actuators.limits.motor_torque": "N m",
}


#: Units of a waypoint's keys (``trajectory.waypoints.<i>.<field>``).
WAYPOINT_UNITS = {"alpha_deg": "deg", "platform_m": "m", "dwell_s": "s", "time_s": "s"}


def machine_key(key: str) -> str | None:
    """The machine key a scenario key names: ``scenarios.0.masses.payload`` and
    ``scenarios.ranges.masses.payload.1`` -> ``masses.payload`` (None for other keys).
    """
    parts = key.split(".")
    if parts[0] != "scenarios" or len(parts) < 3:
        return None
    rest = parts[2:]
    if parts[1] == "ranges" and rest and rest[-1].isdigit():  # the range's lo (0) or hi (1)
        rest = rest[:-1]
    return ".".join(rest) or None


def unit_of(key: str) -> str:
    """Unit of a dotted problem key, e.g. ``"limits.torque.0.1"`` -> ``"N m"`` ('' if none);
    a scenario's key has the unit of the machine key it changes.
    """
    parts = key.split(".")
    if parts[:2] == ["trajectory", "waypoints"] and len(parts) > 3:
        return WAYPOINT_UNITS.get(parts[3], "")
    inner = machine_key(key)
    if inner is not None:
        return unit_of(inner)
    best = max((k for k in KEY_UNITS if key == k or key.startswith(k + ".")), key=len, default="")
    return KEY_UNITS.get(best, "")


def quantity_label(name: str, symbol: str | None = None) -> str:
    """Axis or column label with its unit, e.g. ``quantity_label("E")`` -> ``"E [J]"``."""
    return f"{symbol or name} [{QUANTITY_UNITS[name]}]"


#: Names people read, for axis labels of swept keys (the dotted key stays beside it).
KEY_NAMES: dict[str, str] = {
    "masses.platform": "platform mass",
    "masses.payload": "payload",
    "masses.crank": "crank mass",
    "masses.coupler": "coupler mass",
    "masses.bar": "bar mass",
    "geometry.a": "frame link a",
    "geometry.b": "crank b",
    "geometry.h": "bar h",
    "geometry.r_p": "platform radius",
    "geometry.r_b": "base radius",
    "gravity": "gravity",
    "limits.time.0": "lower time limit",
    "limits.time.1": "upper time limit",
    "objective.weights.0": "weight K1 (energy)",
    "objective.weights.1": "weight K2 (time)",
    "objective.weights.2": "weight K3 (jerk)",
    "epsilon.jerk": "jerk bound",
    "epsilon.time": "time bound",
    "trajectory.initial_time": "T0",
    "actuators.gear_ratio": "gear ratio",
    "actuators.rotor_inertia": "rotor inertia",
    "actuators.viscous": "viscous friction",
    "actuators.coulomb": "Coulomb friction",
    "actuators.torque_constant": "torque constant",
    "actuators.resistance": "winding resistance",
    "actuators.regeneration": "regeneration efficiency",
}


def key_label(key: str) -> str:
    """An axis label for a problem key: its readable name, the key and the unit."""
    unit = unit_of(key) or "-"
    inner = machine_key(key)
    name = KEY_NAMES.get(key) or (f"scenario {KEY_NAMES[inner]}" if inner in KEY_NAMES else None)
    return f"{name} ({key}) [{unit}]" if name else f"{key} [{unit}]"
