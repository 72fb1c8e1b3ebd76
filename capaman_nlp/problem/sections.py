"""The sections of a problem file, as frozen dataclasses validated on construction.

Units as in problem files: metres, kilograms, seconds, newton-metres, **degrees** for
angles. Every violation raises one :class:`~capaman_nlp.exceptions.ProblemError` naming
the dotted key and the value.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..exceptions import ProblemError
from ..model.sampling import ENERGY_MODES
from .checks import integer, interval, interval_bounds, magnitudes, number, vector
from .waypoints import Waypoint, waypoints_from_data

BOUNDARIES = ("acceleration", "velocity")

#: Physically meaningful ranges (SI). Lengths from 0.1 mm to 100 m, masses up to 10 t;
#: times up to 60 s, because every plan is verified on a 1 kHz grid (60 000 samples).
MIN_LENGTH, MAX_LENGTH = 1e-4, 100.0
MIN_MASS, MAX_MASS = 1e-6, 1e4
MIN_TIME, MAX_TIME = 1e-3, 60.0
MAX_GRAVITY = 100.0
MAX_DEGREE, MAX_CONTROL_POINTS, MAX_NODES_PER_SPAN = 7, 400, 20
#: trajectory.periods: the periods a run-in plan executes (every one is in the NLP).
MAX_PERIODS, DEFAULT_PERIODS = 20, 2


@dataclass(frozen=True)
class Geometry:
    """Link lengths [m] (paper's Tables 1 and 4) and the slider stroke range [m]."""

    a: float  # frame link a_i = coupler c_i
    b: float  # crank b_i = follower d_i
    h: float  # connecting bar h_i
    r_p: float  # platform radius, P to H_i
    r_b: float  # base radius, O to O_i
    stroke: tuple[float, float]  # passive prismatic joint s_i range

    def __post_init__(self) -> None:
        for k in ("a", "b", "h", "r_p", "r_b"):
            object.__setattr__(
                self,
                k,
                number(
                    f"geometry.{k}", getattr(self, k), low=MIN_LENGTH, high=MAX_LENGTH, unit="m"
                ),
            )
        object.__setattr__(
            self,
            "stroke",
            interval("geometry.stroke", self.stroke, low=-MAX_LENGTH, high=MAX_LENGTH, unit="m"),
        )


@dataclass(frozen=True)
class Masses:
    """Body masses [kg]; ``crank`` is each of b_i and d_i; ``payload`` rides on the platform."""

    platform: float
    crank: float
    coupler: float
    bar: float
    payload: float = 0.0

    def __post_init__(self) -> None:
        for k in ("platform", "crank", "coupler", "bar"):
            object.__setattr__(
                self,
                k,
                number(
                    f"masses.{k}",
                    getattr(self, k),
                    positive=True,
                    low=MIN_MASS,
                    high=MAX_MASS,
                    unit="kg",
                ),
            )
        object.__setattr__(
            self,
            "payload",
            number("masses.payload", self.payload, nonneg=True, high=MAX_MASS, unit="kg"),
        )


@dataclass(frozen=True)
class TrajectorySpec:
    """Clamped uniform B-spline of ``degree`` with ``control_points`` per crank angle.

    ``start_deg``/``end_deg`` [deg] are the rest poses; ``initial_time`` is T0 [s].
    ``boundary``: ``acceleration`` (default) holds v = a = 0 at both ends, which for a
    clamped spline of any degree fixes the first three and the last three control points
    (p0 = p1 = p2 = start, ...), so the torque at t = 0 and Tt is the static holding torque;
    ``velocity`` (the paper's) holds only v = 0 (two control points each end), so the
    acceleration, hence the torque, steps at both ends.
    ``initial_control_points_deg`` (3 x n, deg) the initial trajectory, by default the
    fixed end points and the others evenly spaced between.

    A task (:mod:`.task`): ``waypoints`` between start and end, ``cycle`` (the task ends
    where it starts; no ``end_*``), ``rest_at_start`` (a cycle rests at its start, else it
    flies through it across the wrap); ``start_m`` / ``end_m`` [m] give the start / end
    as platform-centre points instead of crank angles. With waypoints, ``control_points``
    and ``initial_time`` are per segment and for the whole task's motion.

    ``run_in`` (a cycle that flies through its start): plan the motion that executes
    ``periods`` periods of the cycle from rest at the start to rest there, the periodic
    cycle and its run-in and run-out together (:mod:`.task`); ``initial_time`` and
    ``limits.time`` are then for that whole motion.
    """

    control_points: int
    initial_time: float
    start_deg: tuple[float, float, float] | None = None
    end_deg: tuple[float, float, float] | None = None
    degree: int = 3
    initial_control_points_deg: tuple[tuple[float, ...], ...] | None = None
    boundary: str = "acceleration"
    start_m: tuple[float, float, float] | None = None
    end_m: tuple[float, float, float] | None = None
    waypoints: tuple[Waypoint, ...] = ()
    cycle: bool = False
    rest_at_start: bool = True
    run_in: bool = False
    periods: int | None = None

    @property
    def run_in_periods(self) -> int:
        """The periods a run-in plan executes (``periods``, default :data:`DEFAULT_PERIODS`),
        0 without a run-in.
        """
        return (self.periods or DEFAULT_PERIODS) if self.run_in else 0

    @property
    def fixed_ends(self) -> int:
        """Control points fixed at each end: 3 (v = a = 0) or 2 (v = 0)."""
        return 3 if self.boundary == "acceleration" else 2

    def __post_init__(self) -> None:
        if self.boundary not in BOUNDARIES:
            raise ProblemError("trajectory.boundary", self.boundary, f"must be one of {BOUNDARIES}")
        deg = integer("trajectory.degree", self.degree, 3, MAX_DEGREE)
        m = self.fixed_ends
        n = integer(
            "trajectory.control_points",
            self.control_points,
            max(2 * m + 1, deg + 1),
            MAX_CONTROL_POINTS,
        )
        object.__setattr__(self, "degree", deg)
        object.__setattr__(self, "control_points", n)
        self._check_task()
        object.__setattr__(
            self,
            "initial_time",
            number(
                "trajectory.initial_time",
                self.initial_time,
                positive=True,
                low=MIN_TIME,
                high=MAX_TIME,
                unit="s",
            ),
        )
        key = "trajectory.initial_control_points_deg"
        cp = self.initial_control_points_deg
        if cp is not None:
            if self.start_deg is None or self.end_deg is None:
                raise ProblemError(
                    key, "<given>", "needs start_deg and end_deg (crank angles) to match"
                )
            if not isinstance(cp, (list, tuple)) or len(cp) != 3:
                raise ProblemError(key, cp, f"must be 3 rows of {n} numbers")
            rows = tuple(vector(f"{key}.{i}", r, n) for i, r in enumerate(cp))
            for i, r in enumerate(rows):
                # The ends are built into the formulation, so the initial trajectory must
                # honour them too.
                if not (
                    all(v == self.start_deg[i] for v in r[:m])
                    and all(v == self.end_deg[i] for v in r[-m:])
                ):
                    raise ProblemError(
                        f"{key}.{i}",
                        list(r),
                        f"must start with start_deg {m} times and end "
                        f"with end_deg {m} times (trajectory.boundary = {self.boundary})",
                    )
            object.__setattr__(self, "initial_control_points_deg", rows)

    def _check_task(self) -> None:
        """Start and end given once each (crank or platform space); the task's keys."""
        for flag in ("cycle", "rest_at_start", "run_in"):
            if not isinstance(getattr(self, flag), bool):
                raise ProblemError(
                    f"trajectory.{flag}", getattr(self, flag), "must be true or false"
                )
        object.__setattr__(
            self,
            "waypoints",
            waypoints_from_data(
                list(self.waypoints) if isinstance(self.waypoints, list) else self.waypoints
            ),
        )
        ends = ("start",) if self.cycle else ("start", "end")
        if not self.rest_at_start and not self.cycle:
            raise ProblemError(
                "trajectory.rest_at_start",
                False,
                "is for a cycle (trajectory.cycle: true); an open task always rests at its start",
            )
        self._check_run_in()
        if self.cycle:
            given = [k for k in ("end_deg", "end_m") if getattr(self, k) is not None]
            if given:
                raise ProblemError(
                    f"trajectory.{given[0]}",
                    getattr(self, given[0]),
                    "a cycle ends where it starts (trajectory.cycle: true): give no end",
                )
            if not self.waypoints:
                raise ProblemError(
                    "trajectory.waypoints", [], "a cycle needs at least one waypoint"
                )
        for end in ends:
            deg, m = getattr(self, f"{end}_deg"), getattr(self, f"{end}_m")
            if deg is None and m is None:
                raise ProblemError(f"trajectory.{end}_deg", None, "missing required key")
            if m is not None:
                object.__setattr__(self, f"{end}_m", vector(f"trajectory.{end}_m", m, 3, unit="m"))
            if deg is not None:
                object.__setattr__(self, f"{end}_deg", vector(f"trajectory.{end}_deg", deg, 3))
        if self.is_task and self.initial_control_points_deg is not None:
            raise ProblemError(
                "trajectory.initial_control_points_deg",
                "<given>",
                "is for single moves; a task starts from its straight interpolation",
            )

    def _check_run_in(self) -> None:
        """``run_in`` only for a cycle that flies through its start; ``periods`` only with it."""
        if self.run_in and not (self.cycle and not self.rest_at_start):
            raise ProblemError(
                "trajectory.run_in",
                True,
                "is for a cycle that flies through its start "
                "(trajectory.cycle: true, trajectory.rest_at_start: false); a cycle that rests "
                "there, or an open task, already starts and ends at rest",
            )
        if self.periods is not None:
            if not self.run_in:
                raise ProblemError(
                    "trajectory.periods",
                    self.periods,
                    "needs trajectory.run_in: true (the periods a run-in plan executes)",
                )
            object.__setattr__(
                self, "periods", integer("trajectory.periods", self.periods, 1, MAX_PERIODS)
            )

    @property
    def is_task(self) -> bool:
        """More than one segment (waypoints) or a cycle."""
        return bool(self.waypoints) or self.cycle


@dataclass(frozen=True)
class Limits:
    """Crank-angle box [deg] (3 pairs), travel-time range [s], optional torque range [N m],
    optional kinematic limits on the magnitudes of the crank rates [rad/s] (velocity),
    accelerations [rad/s^2] (acceleration) and jerks [rad/s^3] (jerk), each one number for
    all legs or three, one per leg.
    """

    alpha_deg: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    time: tuple[float, float]
    torque: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] | None = None
    velocity: tuple[float, float, float] | None = None
    acceleration: tuple[float, float, float] | None = None
    jerk: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        for k, unit in (("velocity", "rad/s"), ("acceleration", "rad/s^2"), ("jerk", "rad/s^3")):
            object.__setattr__(self, k, magnitudes(f"limits.{k}", getattr(self, k), unit))
        a = self.alpha_deg
        if not isinstance(a, (list, tuple)) or len(a) != 3:
            raise ProblemError("limits.alpha_deg", a, "must be three pairs [lo, hi] in degrees")
        object.__setattr__(
            self, "alpha_deg", tuple(interval(f"limits.alpha_deg.{i}", p) for i, p in enumerate(a))
        )
        object.__setattr__(
            self,
            "time",
            interval(
                "limits.time", self.time, positive=True, low=MIN_TIME, high=MAX_TIME, unit="s"
            ),
        )
        tq = self.torque
        if tq is not None:
            if (
                isinstance(tq, (list, tuple))
                and len(tq) == 2
                and not isinstance(tq[0], (list, tuple))
            ):
                tq = [tq, tq, tq]  # one pair for all legs
            if not isinstance(tq, (list, tuple)) or len(tq) != 3:
                raise ProblemError(
                    "limits.torque", self.torque, "must be [lo, hi] or three pairs [lo, hi] in N m"
                )
            object.__setattr__(
                self,
                "torque",
                tuple(interval_bounds(f"limits.torque.{i}", p) for i, p in enumerate(tq)),
            )


#: objective.reference: E0 [J] and J0 [rad/s^3] that mean a motion (f divides by them).
REFERENCE_RANGE = {"energy": (1e-9, 1e9, "J"), "jerk": (1e-6, 1e12, "rad/s^3")}
#: The largest weight: f is a relative sum, and 1e300 overflowed the NLP to NaN.
MAX_WEIGHT = 1e6
#: objective.scenarios: the energy term of a robust problem is the nominal machine's, the
#: worst over the scenarios (an epigraph) or their mean.
SCENARIO_OBJECTIVES = ("nominal", "worst", "mean")


@dataclass(frozen=True)
class Objective:
    """Weights (K1 energy, K2 time, K3 jerk) of eq. (15), the energy definition and, for a
    robust problem, which scenarios' energy the objective takes (:data:`SCENARIO_OBJECTIVES`).
    """

    weights: tuple[float, float, float]
    energy: str = "absolute"
    reference: dict[str, float] | None = None  # {energy: E0 [J], jerk: J0 [rad/s^3]}
    scenarios: str = "nominal"

    def __post_init__(self) -> None:
        ref = self.reference
        if ref is not None:
            if (
                not isinstance(ref, dict)
                or not ref
                or any(k not in ("energy", "jerk") for k in ref)
            ):
                raise ProblemError(
                    "objective.reference",
                    ref,
                    "must be a mapping with energy [J] and/or jerk [rad/s^3]",
                )
            object.__setattr__(
                self,
                "reference",
                {
                    k: number(
                        f"objective.reference.{k}",
                        v,
                        positive=True,
                        low=REFERENCE_RANGE[k][0],
                        high=REFERENCE_RANGE[k][1],
                        unit=REFERENCE_RANGE[k][2],
                    )
                    for k, v in ref.items()
                },
            )
        w = vector("objective.weights", self.weights, 3, nonneg=True, high=MAX_WEIGHT)
        if sum(w) <= 0.0:
            raise ProblemError("objective.weights", list(w), "must not all be zero")
        object.__setattr__(self, "weights", w)
        if self.energy not in ENERGY_MODES:
            raise ProblemError("objective.energy", self.energy, f"must be one of {ENERGY_MODES}")
        if self.scenarios not in SCENARIO_OBJECTIVES:
            raise ProblemError(
                "objective.scenarios", self.scenarios, f"must be one of {SCENARIO_OBJECTIVES}"
            )


@dataclass(frozen=True)
class Transcription:
    """How the continuous problem is discretised: Gauss-Legendre nodes per knot span."""

    nodes_per_span: int = 5

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "nodes_per_span",
            integer("transcription.nodes_per_span", self.nodes_per_span, 1, MAX_NODES_PER_SPAN),
        )
