"""A waypoint of a task (``trajectory.waypoints``), validated on construction.

Each waypoint is given either in crank space, ``alpha_deg: [a1, a2, a3]`` [deg], or in
platform space, ``platform_m: [x, y, z]`` [m] (the platform centre P, turned into crank
angles by inverse kinematics when the problem is built). ``stop: true`` makes the task
rest there (v = 0, and a = 0 with ``trajectory.boundary: acceleration``), for
``dwell_s`` [s]; otherwise the task flies through it with continuous rate and
acceleration. ``time_s: [lo, hi]`` [s] bounds the time at which the task reaches it
(from the task's start; for a stop, its arrival).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..exceptions import ProblemError
from .checks import interval, mapping, number, vector

MAX_WAYPOINTS = 50
MAX_DWELL = 60.0  # s
WAYPOINT_KEYS = ("alpha_deg", "platform_m", "stop", "dwell_s", "time_s")
MAX_COORDINATE = 100.0  # m


@dataclass(frozen=True)
class Waypoint:
    """One waypoint (module doc); ``key`` is its dotted key, for messages."""

    alpha_deg: tuple[float, float, float] | None = None
    platform_m: tuple[float, float, float] | None = None
    stop: bool = False
    dwell_s: float = 0.0
    time_s: tuple[float, float] | None = None
    key: str = "trajectory.waypoints.0"

    def __post_init__(self) -> None:
        k = self.key
        if (self.alpha_deg is None) == (self.platform_m is None):
            raise ProblemError(
                k,
                {"alpha_deg": self.alpha_deg, "platform_m": self.platform_m},
                "needs exactly one of alpha_deg [deg] or platform_m [m]",
            )
        if self.alpha_deg is not None:
            object.__setattr__(
                self, "alpha_deg", vector(f"{k}.alpha_deg", self.alpha_deg, 3, unit="deg")
            )
        else:
            object.__setattr__(
                self,
                "platform_m",
                vector(
                    f"{k}.platform_m",
                    self.platform_m,
                    3,
                    low=-MAX_COORDINATE,
                    high=MAX_COORDINATE,
                    unit="m",
                ),
            )
        if not isinstance(self.stop, bool):
            raise ProblemError(f"{k}.stop", self.stop, "must be true or false")
        dwell = number(f"{k}.dwell_s", self.dwell_s, nonneg=True, high=MAX_DWELL, unit="s")
        if dwell > 0 and not self.stop:
            raise ProblemError(
                f"{k}.dwell_s", self.dwell_s, "needs stop: true (the task rests only at a stop)"
            )
        object.__setattr__(self, "dwell_s", dwell)
        if self.time_s is not None:
            object.__setattr__(
                self,
                "time_s",
                interval(f"{k}.time_s", self.time_s, nonneg=True, high=MAX_DWELL, unit="s"),
            )

    def to_dict(self) -> dict[str, Any]:
        """As in a problem file (only the keys given or set)."""
        d: dict[str, Any] = (
            {"alpha_deg": list(self.alpha_deg)}
            if self.alpha_deg is not None
            else {"platform_m": list(self.platform_m or ())}
        )
        if self.stop:
            d["stop"] = True
            if self.dwell_s:
                d["dwell_s"] = self.dwell_s
        if self.time_s is not None:
            d["time_s"] = list(self.time_s)
        return d


def waypoints_from_data(data: Any) -> tuple[Waypoint, ...]:
    """The ``trajectory.waypoints`` list (None or a list of mappings) as waypoints."""
    if data is None:
        return ()
    if isinstance(data, tuple) and all(isinstance(w, Waypoint) for w in data):
        return data
    if not isinstance(data, list):
        raise ProblemError("trajectory.waypoints", data, "must be a list of waypoints")
    if len(data) > MAX_WAYPOINTS:
        raise ProblemError(
            "trajectory.waypoints", f"<{len(data)} waypoints>", f"at most {MAX_WAYPOINTS}"
        )
    out = []
    for i, w in enumerate(data):
        key = f"trajectory.waypoints.{i}"
        out.append(Waypoint(**mapping(key, w, WAYPOINT_KEYS, ()), key=key))
    return tuple(out)
