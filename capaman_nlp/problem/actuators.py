"""The ``actuators`` section of a problem: a geared DC motor at each crank.

Every value is one number for all legs or three, one per leg (SI units; see
:mod:`capaman_nlp.model.actuators` for the model):

=====================  =========  =====================================================
key                    unit       meaning
=====================  =========  =====================================================
gear_ratio             -          N, motor turns per crank turn (> 0)
rotor_inertia          kg m^2     J_r of rotor + gearbox input, motor side (>= 0)
viscous                N m s/rad  b_v, viscous friction at the joint (>= 0)
coulomb                N m        tau_c, Coulomb friction at the joint (>= 0)
torque_constant        N m/A      k_t (= back-EMF constant in V s/rad) (> 0)
resistance             Ohm        R, winding (terminal) resistance (>= 0)
regeneration           -          ``none`` or an efficiency eta in [0, 1] of the
                                  braking power returned to the supply
coulomb_smoothing      rad/s      eps of the NLP's smoothed Coulomb sign (default 0.01)
limits.current         A          |I| bound (optional)
limits.voltage         V          |U| = |k_t N alpha' + R I| bound: the supply (optional)
limits.motor_torque    N m        |tau_m| bound at the motor shaft (optional)
=====================  =========  =====================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.actuators import ACTUATOR_NAMES
from .checks import magnitudes, mapping, number, vector

#: Physical ranges (SI): gear ratios up to 10 000, rotor inertia up to 1 kg m^2,
#: friction up to 1000 N m (s/rad), torque constants 1e-4 .. 100 N m/A, resistance up to 1 kOhm.
RANGES = {
    "gear_ratio": (1e-3, 1e4, "", True),
    "rotor_inertia": (0.0, 1.0, "kg m^2", False),
    "viscous": (0.0, 1e3, "N m s/rad", False),
    "coulomb": (0.0, 1e3, "N m", False),
    "torque_constant": (1e-4, 100.0, "N m/A", True),
    "resistance": (0.0, 1e3, "Ohm", False),
    "coulomb_smoothing": (1e-6, 10.0, "rad/s", True),
}
LIMIT_UNITS = {"current": "A", "voltage": "V", "motor_torque": "N m"}
DEFAULT_SMOOTHING = 0.01  # rad/s


def per_leg(
    key: str, value: Any, low: float, high: float, unit: str, positive: bool
) -> tuple[float, float, float]:
    """One number for all legs, or three (one per leg), each within [low, high] ``unit``."""
    kw: dict[str, Any] = {
        "positive": positive,
        "nonneg": True,
        "low": low,
        "high": high,
        "unit": unit,
    }
    if isinstance(value, (list, tuple)):
        if len(value) != 3:
            raise ProblemError(
                key, value, f"must be one number or three (one per leg) in {unit or '-'}"
            )
        v = vector(key, value, 3, **kw)
        return (v[0], v[1], v[2])
    x = number(key, value, **kw)
    return (x, x, x)


def _regeneration(value: Any) -> tuple[float, float, float] | str:
    if value == "none":
        return "none"
    if isinstance(value, str):
        raise ProblemError(
            "actuators.regeneration", value, "must be 'none' or an efficiency in [0, 1]"
        )
    return per_leg("actuators.regeneration", value, 0.0, 1.0, "", False)


@dataclass(frozen=True)
class Actuators:
    """A geared DC motor per leg (module doc); tuples hold one value per leg."""

    gear_ratio: tuple[float, float, float]
    torque_constant: tuple[float, float, float]
    resistance: tuple[float, float, float]
    rotor_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    viscous: tuple[float, float, float] = (0.0, 0.0, 0.0)
    coulomb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    regeneration: tuple[float, float, float] | str = "none"
    coulomb_smoothing: tuple[float, float, float] = (DEFAULT_SMOOTHING,) * 3
    limits: dict[str, tuple[float, float, float] | None] | None = None

    def __post_init__(self) -> None:
        for k, (low, high, unit, positive) in RANGES.items():
            object.__setattr__(
                self, k, per_leg(f"actuators.{k}", getattr(self, k), low, high, unit, positive)
            )
        object.__setattr__(self, "regeneration", _regeneration(self.regeneration))
        if self.limits is not None:
            lim = mapping("actuators.limits", self.limits, tuple(LIMIT_UNITS), ())
            object.__setattr__(
                self,
                "limits",
                {
                    k: magnitudes(f"actuators.limits.{k}", v, LIMIT_UNITS[k], high=1e6)
                    for k, v in lim.items()
                },
            )

    @property
    def efficiency(self) -> np.ndarray:
        """(3,) fraction eta of the braking power returned to the supply (0 for ``none``)."""
        return (
            np.zeros(3) if self.regeneration == "none" else np.array(self.regeneration, dtype=float)
        )

    @property
    def parameters(self) -> np.ndarray:
        """(3, 8) parameters, columns in the order of ``model.actuators.ACTUATOR_NAMES``."""
        cols = {
            k: np.array(getattr(self, k), dtype=float)
            for k in ACTUATOR_NAMES
            if k != "regeneration"
        }
        cols["regeneration"] = self.efficiency
        return np.stack([cols[k] for k in ACTUATOR_NAMES], axis=1)

    def limit(self, kind: str) -> np.ndarray:
        """(3,) bound on |current| [A], |voltage| [V] or |motor_torque| [N m]; inf where none."""
        v = (self.limits or {}).get(kind)  # null: that limit is open
        return np.full(3, np.inf) if v is None else np.array(v, dtype=float)


def actuators_from_dict(data: Any) -> Actuators:
    """Map the ``actuators`` mapping of a problem file onto :class:`Actuators`."""
    names = (
        "gear_ratio",
        "torque_constant",
        "resistance",
        "rotor_inertia",
        "viscous",
        "coulomb",
        "regeneration",
        "coulomb_smoothing",
        "limits",
    )
    return Actuators(
        **mapping("actuators", data, names, ("gear_ratio", "torque_constant", "resistance"))
    )
