"""Problem data: frozen, validated dataclasses.

Units as in problem files: metres, kilograms, seconds, newton-metres, **degrees** for
angles. Inside the dataclasses angles stay in degrees (as written); the ``*_rad``
properties give radians, which is what every computation uses. Every violation raises
one :class:`~capaman_nlp.exceptions.ProblemError` naming the dotted key and the value.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.machine import plate_inertia
from ..model.timeline import Timeline
from .actuators import Actuators, actuators_from_dict
from .checks import file_name, mapping, number, set_dotted, vector
from .poses import pose_check
from .scenarios import NOMINAL, Scenarios, crank_space, machine_problems, scenarios_from_data
from .sections import (
    MAX_GRAVITY,
    MAX_LENGTH,
    MAX_MASS,
    Geometry,
    Limits,
    Masses,
    Objective,
    TrajectorySpec,
    Transcription,
)
from .task import (
    MIN_SEGMENT_TIME,
    TaskPoint,
    check_times,
    initial_control_points,
    initial_segment_times,
    resolve_end,
    resolve_points,
    segment_ends,
)


@dataclass(frozen=True)
class Problem:
    """A complete, validated CaPaMan trajectory-planning problem (see module doc)."""

    name: str
    geometry: Geometry
    masses: Masses
    trajectory: TrajectorySpec
    limits: Limits
    objective: Objective
    platform_inertia: tuple[float, float, float] | None = None  # kg m^2, MP frame
    gravity: float = 9.81
    transcription: Transcription = field(default_factory=Transcription)
    actuators: Actuators | None = None  # geared DC motors, optional
    scenarios: Scenarios | None = None  # robust planning, optional

    def __post_init__(self) -> None:
        file_name("name", self.name)
        if self.platform_inertia is None:
            m, r = self.masses.platform, self.geometry.r_p
            # Thin uniform equilateral plate of circumradius r_p (docs/model.md).
            object.__setattr__(self, "platform_inertia", plate_inertia(m, r))
        inertia = vector(
            "platform_inertia",
            self.platform_inertia,
            3,
            positive=True,
            high=MAX_MASS * MAX_LENGTH**2,
            unit="kg m^2",
        )
        ixx, iyy, izz = inertia
        if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:
            raise ProblemError(
                "platform_inertia",
                list(inertia),
                "principal moments must satisfy the triangle inequality",
            )
        object.__setattr__(self, "platform_inertia", inertia)
        object.__setattr__(
            self,
            "gravity",
            number("gravity", self.gravity, nonneg=True, high=MAX_GRAVITY, unit="m/s^2"),
        )
        if self.objective.energy == "electrical" and self.actuators is None:
            raise ProblemError(
                "objective.energy", "electrical", "needs an actuators section (the motor model)"
            )
        self._resolve_ends()
        self._check_poses()
        object.__setattr__(self, "_points", resolve_points(self))
        check_times(self.task_points, self.limits.time, MIN_SEGMENT_TIME)
        n = self.trajectory.control_points
        for k, (left, right) in enumerate(
            segment_ends(self.task_points, self.trajectory.fixed_ends, self.trajectory.cycle)
        ):
            if n < left + right + 1:
                raise ProblemError(
                    "trajectory.control_points",
                    n,
                    f"segment {k + 1} fixes {left} + {right} "
                    f"control points at its ends: needs at least {left + right + 1}",
                )
        self._resolve_scenarios()

    def _resolve_scenarios(self) -> None:
        """Every scenario as a validated problem (:mod:`.scenarios`), kept with this one."""
        if self.scenarios is None:
            if self.objective.scenarios != "nominal":
                raise ProblemError(
                    "objective.scenarios", self.objective.scenarios, "needs a scenarios section"
                )
            object.__setattr__(self, "_machines", ((NOMINAL, self),))
            return
        object.__setattr__(self, "scenarios", scenarios_from_data(self.scenarios))
        assert self.scenarios is not None
        base = self.to_dict()
        base.pop("scenarios")
        base["objective"]["scenarios"] = "nominal"
        crank_space(base, [np.degrees(pt.alpha).tolist() for pt in self.task_points])
        others = machine_problems(self.scenarios, base, problem_from_dict, self._default_inertia())
        object.__setattr__(self, "_machines", ((NOMINAL, self), *others))

    def _resolve_ends(self) -> None:
        """Crank angles of a start / end given in platform space, and a cycle's end (its
        start). Set on the freshly built trajectory section, so the rest of the code reads
        ``start_deg`` / ``end_deg`` as for any problem; ``to_dict`` writes what was given.
        """
        t = self.trajectory
        for end in ("start", "end"):
            if getattr(t, f"{end}_m") is not None:
                if getattr(t, f"{end}_deg") is not None and not getattr(
                    t, f"_{end}_resolved", False
                ):
                    raise ProblemError(
                        f"trajectory.{end}_deg",
                        list(getattr(t, f"{end}_deg")),
                        f"give one of {end}_deg and {end}_m",
                    )
                deg = tuple(float(v) for v in np.degrees(resolve_end(self, end)))
                object.__setattr__(t, f"{end}_deg", deg)
                object.__setattr__(t, f"_{end}_resolved", True)
        if t.cycle:
            object.__setattr__(t, "end_deg", t.start_deg)

    def _check_poses(self) -> None:
        box = self.limits.alpha_deg
        for key, given in (
            ("trajectory.start_deg", self.trajectory.start_deg),
            ("trajectory.end_deg", self.trajectory.end_deg),
        ):
            pose = tuple(given or ())  # resolved by now (_resolve_ends)
            for i, (v, (lo, hi)) in enumerate(zip(pose, box)):
                if not lo <= v <= hi:
                    raise ProblemError(
                        f"{key}.{i}", v, f"outside limits.alpha_deg.{i} = [{lo}, {hi}]"
                    )
            pose_check(self, np.radians(pose), key, strokes=False)
        cp = self.trajectory.initial_control_points_deg
        if cp is not None:
            for i, row in enumerate(cp):
                lo, hi = box[i]
                if min(row) < lo or max(row) > hi:
                    raise ProblemError(
                        f"trajectory.initial_control_points_deg.{i}",
                        list(row),
                        f"outside limits.alpha_deg.{i} = [{lo}, {hi}]",
                    )

    # ----------------------------------------------------------------- the task
    @property
    def task_points(self) -> tuple[TaskPoint, ...]:
        """The S + 1 points of the task (:mod:`.task`): start, waypoints, end;
        2 for a single move.
        """
        points: tuple[TaskPoint, ...] = self.__dict__["_points"]
        return points

    @property
    def segments(self) -> int:
        """Number of segments S (1 for a single move)."""
        return len(self.task_points) - 1

    @property
    def is_task(self) -> bool:
        """Waypoints or a cycle: more than a single rest-to-rest move."""
        return self.trajectory.is_task

    @property
    def dwells(self) -> np.ndarray:
        """(S + 1,) rest time [s] at each point of the task (0 but at the stops)."""
        return np.array([p.dwell for p in self.task_points])

    @property
    def dwell_time(self) -> float:
        """Total rest time at the stops [s]."""
        return float(self.dwells.sum())

    @property
    def reference_time(self) -> float:
        """T0 of eq. (15) [s]: the initial trajectory's motion (``trajectory.initial_time``)
        plus the task's dwells, so that Tt/T0 = 1 for the initial task.
        """
        return float(self.trajectory.initial_time) + self.dwell_time

    @property
    def initial_segment_times(self) -> np.ndarray:
        """(S,) segment times [s] of the initial task (``initial_time`` split by crank distance)."""
        return initial_segment_times(self.task_points, self.trajectory.initial_time)

    @property
    def initial_task_control_points(self) -> np.ndarray:
        """(S, 3, n) control points [rad] of the initial task
        (for S = 1: the initial trajectory).
        """
        if not self.is_task:
            return self.initial_control_points_rad[None]
        t = self.trajectory
        return initial_control_points(self.task_points, t.control_points, t.fixed_ends, t.cycle)

    @property
    def initial_path(self) -> Timeline:
        """The initial trajectory or task on one time axis (with the dwells)."""
        if not self.is_task:
            return Timeline.of(
                self.initial_control_points_rad,
                self.trajectory.initial_time,
                self.trajectory.degree,
            )
        return Timeline.of(
            self.initial_task_control_points,
            self.initial_segment_times,
            self.trajectory.degree,
            self.dwells,
        )

    # ----------------------------------------------------------------- scenarios
    @property
    def machines(self) -> tuple[tuple[str, Problem], ...]:
        """(name, problem) of every machine the plan must hold on: the nominal (this
        problem, named ``nominal``) first, then the scenarios (:mod:`.scenarios`).
        """
        machines: tuple[tuple[str, Problem], ...] = self.__dict__["_machines"]
        return machines

    @property
    def is_robust(self) -> bool:
        """More than one machine: a ``scenarios`` section."""
        return self.scenarios is not None

    def scenario(self, name: str) -> Problem:
        """The problem of scenario ``name`` (``nominal``: this one)."""
        for n, p in self.machines:
            if n == name:
                return p
        raise ProblemError(
            "scenario", name, f"no such scenario (known: {', '.join(n for n, _ in self.machines)})"
        )

    def nominal(self) -> Problem:
        """This problem without its scenarios: the plan for the nominal machine only."""
        if self.scenarios is None:
            return self
        d = self.to_dict()
        d.pop("scenarios")
        d["objective"]["scenarios"] = "nominal"
        return problem_from_dict(d)

    # ----------------------------------------------------------------- derived data
    @property
    def model_parameters(self) -> np.ndarray:
        """(13,) model parameters in the order of ``model.machine.PARAM_NAMES`` (SI).

        ``M`` is the platform mass plus the payload (a point mass at P).
        """
        g, m = self.geometry, self.masses
        return np.array(
            [
                g.a,
                g.b,
                g.h,
                g.r_p,
                g.r_b,
                m.platform + m.payload,
                m.crank,
                m.coupler,
                m.bar,
                *self.inertia,
                self.gravity,
            ],
            dtype=float,
        )

    @property
    def inertia(self) -> tuple[float, float, float]:
        """Principal inertia of the platform [kg m^2] (the default plate filled in)."""
        return self.platform_inertia or plate_inertia(self.masses.platform, self.geometry.r_p)

    @property
    def alpha_limits_rad(self) -> np.ndarray:
        """(3, 2) crank-angle limits [rad]."""
        return np.radians(np.array(self.limits.alpha_deg, dtype=float))

    @property
    def start_rad(self) -> np.ndarray:
        """(3,) start pose [rad]."""
        return np.radians(np.array(self.trajectory.start_deg, dtype=float))

    @property
    def end_rad(self) -> np.ndarray:
        """(3,) end pose [rad]."""
        return np.radians(np.array(self.trajectory.end_deg, dtype=float))

    @property
    def initial_control_points_rad(self) -> np.ndarray:
        """(3, n) control points of the initial trajectory [rad]."""
        cp = self.trajectory.initial_control_points_deg
        if cp is not None:
            return np.radians(np.array(cp, dtype=float))
        n, m = self.trajectory.control_points, self.trajectory.fixed_ends
        inner = np.linspace(0.0, 1.0, n - 2 * (m - 1))[:, None]  # p(m-1) .. p(n-m)
        pts = self.start_rad + inner * (self.end_rad - self.start_rad)
        return np.vstack([self.start_rad] * (m - 1) + [pts] + [self.end_rad] * (m - 1)).T

    def kinematic_limits(self, kind: str) -> np.ndarray:
        """(3,) limit on |d^k alpha_i/dt^k| for kind velocity, acceleration or jerk;
        inf where none.
        """
        v = getattr(self.limits, kind)
        return np.full(3, np.inf) if v is None else np.array(v, dtype=float)

    @property
    def actuator_parameters(self) -> np.ndarray | None:
        """(3, 8) motor parameters (``model.actuators.ACTUATOR_NAMES``), or None without motors."""
        return None if self.actuators is None else self.actuators.parameters

    def motor_limits(self, kind: str) -> np.ndarray:
        """(3,) bound on |current| [A], |voltage| [V] or |motor_torque| [N m]; inf where none."""
        return np.full(3, np.inf) if self.actuators is None else self.actuators.limit(kind)

    @property
    def torque_limits(self) -> np.ndarray:
        """(3, 2) torque limits [N m]; +-inf where the problem sets none."""
        if self.limits.torque is None:
            return np.tile([-np.inf, np.inf], (3, 1))
        return np.array(self.limits.torque, dtype=float)

    # ------------------------------------------------------------------ conversions
    def to_dict(self) -> dict[str, Any]:
        """The resolved problem (defaults filled in) as plain YAML/JSON data."""
        d = dataclasses.asdict(self)

        def plain(x: Any) -> Any:
            if isinstance(x, dict):
                return {k: plain(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [plain(v) for v in x]
            return x

        d = plain(d)
        for k in ("torque", "velocity", "acceleration", "jerk"):
            if d["limits"][k] is None:
                del d["limits"][k]
        if d["objective"]["reference"] is None:
            del d["objective"]["reference"]
        if d["scenarios"] is None:
            del d["scenarios"]
        else:
            d["scenarios"] = self.scenarios.to_dict() if self.scenarios is not None else None
        if d["objective"]["scenarios"] == "nominal" and self.scenarios is None:
            del d["objective"]["scenarios"]
        if d["actuators"] is None:
            del d["actuators"]
        elif d["actuators"]["limits"] is None:
            del d["actuators"]["limits"]
        _task_dict(self.trajectory, d["trajectory"])
        if d["trajectory"]["initial_control_points_deg"] is None:
            del d["trajectory"]["initial_control_points_deg"]
        return d

    def replace(self, changes: Mapping[str, Any]) -> Problem:
        """A new, re-validated problem with dotted keys set, e.g. ``{"masses.platform": 3.0}``.

        Integer path parts index lists: ``"limits.alpha_deg.1.0"`` is leg 2's lower limit.
        """
        d = self.to_dict()
        for dotted, value in changes.items():
            set_dotted(d, dotted, value)
        explicit = any(
            k == "platform_inertia" or k.startswith("platform_inertia.") for k in changes
        )
        if "platform_inertia" in d and not explicit and self._default_inertia():
            d.pop("platform_inertia")  # keep the default plate consistent with new mass/size
        return problem_from_dict(d)

    def _default_inertia(self) -> bool:
        m, r = self.masses.platform, self.geometry.r_p
        return self.platform_inertia == plate_inertia(m, r)


def _task_dict(t: TrajectorySpec, d: dict[str, Any]) -> None:
    """The task keys of ``to_dict`` as given: platform-space ends instead of their resolved
    crank angles, a cycle without an end, waypoints in their own words, defaults left out.
    """
    d["waypoints"] = [w.to_dict() for w in t.waypoints]
    for end in ("start", "end"):
        if d[f"{end}_m"] is not None:
            d.pop(f"{end}_deg", None)
        else:
            del d[f"{end}_m"]
    if t.cycle:
        d.pop("end_deg", None)
    for k, default in (
        ("waypoints", []),
        ("cycle", False),
        ("rest_at_start", True),
        ("run_in", False),
        ("periods", None),
    ):
        if d[k] == default:
            del d[k]


_TOP = (
    "name",
    "geometry",
    "masses",
    "platform_inertia",
    "gravity",
    "trajectory",
    "limits",
    "objective",
    "transcription",
    "actuators",
    "scenarios",
)
_REQUIRED = ("name", "geometry", "masses", "trajectory", "limits", "objective")


def _section(cls: type, key: str, data: Any, required: Sequence[str]) -> Any:
    names = [f.name for f in dataclasses.fields(cls)]
    return cls(**mapping(key, data, names, required))


def problem_from_dict(data: Any) -> Problem:
    """Map plain data (as from ``yaml.safe_load``) onto a validated :class:`Problem`."""
    d = mapping("", data, _TOP, _REQUIRED)
    d = copy.deepcopy(d)
    kwargs: dict[str, Any] = {
        "name": d["name"],
        "geometry": _section(
            Geometry, "geometry", d["geometry"], ("a", "b", "h", "r_p", "r_b", "stroke")
        ),
        "masses": _section(Masses, "masses", d["masses"], ("platform", "crank", "coupler", "bar")),
        "trajectory": _section(
            TrajectorySpec, "trajectory", d["trajectory"], ("control_points", "initial_time")
        ),
        "limits": _section(Limits, "limits", d["limits"], ("alpha_deg", "time")),
        "objective": _section(Objective, "objective", d["objective"], ("weights",)),
    }
    if d.get("transcription") is not None:
        kwargs["transcription"] = _section(Transcription, "transcription", d["transcription"], ())
    if d.get("actuators") is not None:
        kwargs["actuators"] = actuators_from_dict(d["actuators"])
    if d.get("platform_inertia") is not None:
        kwargs["platform_inertia"] = d["platform_inertia"]
    if d.get("gravity") is not None:
        kwargs["gravity"] = d["gravity"]
    if d.get("scenarios") is not None:
        kwargs["scenarios"] = scenarios_from_data(d["scenarios"])
    try:
        return Problem(**kwargs)
    except TypeError as exc:  # a wrong type reaching a dataclass constructor
        raise ProblemError("<problem>", data, str(exc)) from None
