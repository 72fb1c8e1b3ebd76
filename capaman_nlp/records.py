"""Result records: plain, typed data that every layer above passes around.

A leaf of the package (it imports only the problem and model layers): the planners fill
these records, the reports render them, the studies tabulate them. Nothing here solves
or writes anything. Units are SI (angles in rad), as everywhere inside the code.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from .model.sampling import RATE, Samples, fine_grid, sample_path
from .model.timeline import Timeline
from .problem import Problem


class Status(str, Enum):
    """Outcome of a plan (one set of names across IPOPT, the GA and the studies)."""

    OPTIMAL = "optimal"  # IPOPT converged, fine-grid verification passed
    ACCEPTABLE = "acceptable"  # IPOPT converged to its acceptable level, verified
    FEASIBLE = "feasible"  # GA alone: best individual feasible and verified
    LIMIT_VIOLATED = "limit_violated"  # converged, but a limit is broken on the fine grid
    INFEASIBLE = "infeasible"  # the solver reports the problem infeasible
    FAILED = "failed"  # the solver broke down (no proof of anything)
    INVALID = "invalid"  # a study point whose problem is not valid
    ERROR = "error"  # a study point that raised

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


OK_STATUSES = (Status.OPTIMAL, Status.ACCEPTABLE, Status.FEASIBLE)


@dataclass(frozen=True)
class Metrics:
    """Terms of eq. (15): f [-], E [J], Tt [s], J [rad/s^3]."""

    f: float
    E: float
    Tt: float
    J: float


@dataclass
class ScenarioCheck:
    """One machine's fine-grid check of a robust plan (``Verification.scenarios``), SI units."""

    name: str
    energy_J: float  # E on the fine grid
    energy_quadrature_J: float  # E by the NLP's node quadrature
    peak_torque_Nm: list[float]  # (3,) largest |tau_i|
    peak_current_A: list[float] | None  # (3,) largest |I_i| with motors
    violated: list[str]
    worst: dict[str, list[float]]  # per-leg excesses, as Verification.worst

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return asdict(self)


@dataclass
class Verification:
    """Largest violation of each requirement on the fine grid (0 when satisfied), SI units.

    ``violated`` lists the names of the requirements beyond tolerance; ``worst`` the
    per-leg excesses of the crank angles [rad], strokes [m] and torques [N m].
    """

    alpha_rad: float
    stroke_m: float
    torque_Nm: float
    reach: float
    time_s: float
    start_rad: float
    end_rad: float
    rest_start_rad_s: float
    rest_end_rad_s: float
    energy_fine_grid_J: float
    energy_quadrature_J: float
    energy_rel_diff: float
    jerk_fine_grid_rad_s3: float
    jerk_reported_rad_s3: float
    grid_points: int
    velocity_rad_s: float = 0.0  # excess over limits.velocity
    acceleration_rad_s2: float = 0.0  # excess over limits.acceleration
    jerk_limit_rad_s3: float = 0.0  # excess over limits.jerk (exact per span)
    #: largest jump over the legs at [start, end]: of the acceleration [rad/s^2] (from rest)
    #: and of the torque from the static holding torque [N m]; 0 for smooth ends
    end_steps: dict[str, list[float]] = field(default_factory=dict)
    violated: list[str] = field(default_factory=list)
    worst: dict[str, list[float]] = field(default_factory=dict)
    #: with motors: largest excess over actuators.limits (current_A, voltage_V,
    #: motor_torque_Nm) and where the electrical energy goes [J] (model.actuators.EnergySplit)
    motors: dict[str, float] = field(default_factory=dict)
    energy_split: dict[str, float] | None = None
    #: with motors: the largest |I| [A], |U| [V], |tau_m| [N m] over legs and grid
    motor_peaks: dict[str, float] = field(default_factory=dict)
    #: a task's checks (planning/verify_task.py): waypoints_rad, waypoints_m, continuity,
    #: stops, windows_s, cycle_wrap (largest deviations); empty for a single move
    task: dict[str, float] = field(default_factory=dict)
    #: the largest |tau_i| per leg over the grid [N m]
    peak_torque_Nm: list[float] = field(default_factory=list)
    #: with motors: the largest |I_i| per leg over the grid [A]
    peak_current_A: list[float] = field(default_factory=list)
    #: a robust problem: one :class:`ScenarioCheck` as plain data per machine, the nominal
    #: first; the fields above are the nominal machine's, but ``violated`` (every
    #: machine's) and ``worst`` (the largest excess over the machines)
    scenarios: list[dict[str, Any]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No requirement is violated."""
        return not self.violated

    def to_dict(self) -> dict[str, Any]:
        """Plain data (``solution.json``'s ``verification``)."""
        return asdict(self)


@dataclass(frozen=True)
class ActiveConstraint:
    """A limit binding at an IPOPT solution and df*/d(limit) in SI units (-multiplier/scale)."""

    name: str  # dotted problem key of the limit, e.g. "limits.time.1"
    kind: str  # crank_angle, time, torque, stroke, reach
    leg: int | None
    side: str  # "lo" or "hi"
    where: str  # control point or time of the binding point
    multiplier: float
    df_dlimit: float
    unit: str
    scenario: str | None = None  # a robust problem: the machine whose rows bind (``nominal``, ...)


@dataclass(frozen=True)
class IpoptPass:
    """One IPOPT run of a solve (solves are repeated when bounds are tightened)."""

    return_status: str
    iterations: int
    hessian: str
    violated: list[str]


@dataclass
class SolverInfo:
    """How a plan was produced; ``name`` is ``"ipopt"``, ``"lp"``, ``"ga"`` or ``"precheck"``."""

    name: str
    return_status: str
    build_time_s: float
    solve_time_s: float
    #: wall time [s] of each stage: build, ga, ipopt (IPOPT itself), verification (1 kHz checks)
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class IpoptInfo(SolverInfo):
    """IPOPT's account of a solve."""

    success: bool = False
    iterations: int = 0
    passes: list[IpoptPass] = field(default_factory=list)
    hessian: str = "limited-memory"
    fallback_from: str | None = None  # the limited-memory status that led to "exact"
    nodes_per_span: int = 0
    objective_nlp: float = float("nan")
    compiled: bool = False  # per-node derivatives as compiled C
    #: "full", "kinematic", "kinematic, then full" (a left-out limit bound), or "linear, then
    #: full" (the linear programs' plan broke a dynamic limit: the full NLP from it)
    transcription: str = "full"


@dataclass
class LPInfo(SolverInfo):
    """The minimum-time plan by linear programs (``planning/time_optimal.py``):
    ``return_status`` optimal / infeasible / failed, the LPs solved, the velocity rows cut
    in, a proven lower bound on Tt [s] (the plan's Tt is within ``1e-5`` of it) and the
    LP backend (``highspy``, or ``casadi``'s HiGHS plugin).
    """

    lps: int = 0
    cuts: int = 0
    lower_bound_s: float = float("nan")
    backend: str = "highspy"


@dataclass
class GAInfo(SolverInfo):
    """The GA's account of a run (``return_status`` feasible / no_feasible_individual)."""

    settings: dict[str, Any] = field(default_factory=dict)
    rng_seed: int = 0
    generations: int = 0
    evaluations: int = 0
    best_violation: float = 0.0
    eval_time_s: float = 0.0
    picked_rank: int | None = None  # set when the best individual failed verification
    note: str | None = None


@dataclass(frozen=True)
class Stage:
    """A row of the stage table (GA alone, GA + IPOPT, ...): f, E, Tt, J and wall time."""

    stage: str
    status: Status
    f: float
    E: float
    Tt: float
    J: float
    time_s: float
    start: str | None = None
    starts: int | None = None
    evaluations: int | None = None
    feasible: bool | None = None


@dataclass(frozen=True)
class GAHistory:
    """The GA run behind a plan: per-generation history and totals."""

    history: dict[str, list[float]]
    settings: dict[str, Any]
    rng_seed: int
    evaluations: int
    time_s: float
    eval_time_s: float
    feasible: bool
    f: float


@dataclass(frozen=True)
class StartRecord:
    """One IPOPT start of a multistart."""

    start: int
    ga_f: float
    status: Status
    f: float
    iterations: int
    time_s: float


@dataclass(frozen=True)
class KKTPoint:
    """IPOPT's primal-dual point: what sensitivities are computed from."""

    x: np.ndarray
    p: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    f: float
    hessian: str


@dataclass
class Solution:
    """A solved (or failed) plan; everything ``solution.json`` holds.

    ``status``: see :class:`Status`; IPOPT's or the GA's own word is in ``solver``.
    ``control_points`` (3, n) [rad] and ``travel_time`` [s] define the plan;
    ``knots`` and ``degree`` its clamped B-spline on u = t / Tt.
    """

    problem: Problem
    model: str
    status: Status
    solver: SolverInfo
    control_points: np.ndarray
    travel_time: float
    knots: np.ndarray
    degree: int
    initial: Metrics
    optimal: Metrics
    verification: Verification
    active_constraints: list[ActiveConstraint]
    stages: list[Stage] = field(default_factory=list)
    ga: GAHistory | None = None
    kept: str | None = None  # "ga" or "ipopt", when the GA seeded IPOPT
    multistart: list[StartRecord] | None = None
    kkt: KKTPoint | None = field(default=None, repr=False)
    #: a task: ``control_points`` is (S, 3, n), ``travel_time`` the whole time [s], dwells
    #: included, and these the segment times (S,) [s]
    segment_times: np.ndarray | None = None

    @property
    def path(self) -> Timeline:
        """The plan on one time axis (segments and the dwells at the stops)."""
        if self.segment_times is None:
            return Timeline.of(self.control_points, self.travel_time, self.degree)
        return Timeline.of(
            self.control_points, self.segment_times, self.degree, self.problem.dwells
        )

    @property
    def plan(self) -> tuple[np.ndarray, Any]:
        """(control points, Tt [s] or a task's segment times (S,) [s]): a planner's ``guess``."""
        return self.control_points, (
            self.travel_time if self.segment_times is None else self.segment_times
        )

    @property
    def waypoint_times(self) -> list[float]:
        """Times [s] at which the plan reaches each point of its task (start 0, end last)."""
        return [float(t) for t in self.path.arrivals]

    @property
    def ok(self) -> bool:
        """Converged (or, for the GA alone, feasible) and verified on the fine grid."""
        return self.status in OK_STATUSES and self.verification.ok

    def stage(self, name: str, time_s: float, **more: Any) -> Stage:
        """A row of the stage table for this plan (see :class:`Stage`)."""
        m = self.optimal
        return Stage(
            stage=name, status=self.status, f=m.f, E=m.E, Tt=m.Tt, J=m.J, time_s=time_s, **more
        )

    def sample(self, t: Any = None, *, rate: float = RATE, hold: bool = False) -> Samples:
        """The plan at times ``t`` [s] (default: 0, 1/rate, ..., Tt), see :class:`Samples`.

        ``t``: one time, giving the state at that time (every array without its time
        axis: ``alpha`` (3,), ``reach`` (2,)), or a list or 1-D array of N >= 1 times, giving
        (3, N) arrays. Times must be finite and in [0, Tt] (1e-9 max(1, Tt) s of rounding
        allowed) unless ``hold=True``, which holds the plan's end states outside: the pose
        at 0 before 0 and the final pose after Tt, at rest (rates, accelerations and jerks
        zero, torques the static holding torques, power zero).

        Raises:
            ValueError: naming ``t`` for an empty, non-finite, out-of-range or 2-D ``t``,
                or naming ``rate`` for one that is not finite and > 0 [Hz].
        """
        times = fine_grid(self.travel_time, rate) if t is None else t
        return sample_path(self.problem, self.model, self.path, times, hold=hold)


@dataclass(frozen=True)
class Sensitivity:
    """Sensitivities of the optimum to one problem number theta (dotted key): df*/dtheta
    [1/unit], and of the optimal plan's E [J/unit], Tt [s/unit] and J [rad/s^3 per unit].
    """

    key: str
    value: float
    df_dp: float
    unit: str
    dE_dp: float = float("nan")
    dTt_dp: float = float("nan")
    dJ_dp: float = float("nan")

    @property
    def elasticity(self) -> float:
        """Theta df*/dtheta (divide by f* for the relative elasticity)."""
        return self.value * self.df_dp

    def to_dict(self) -> dict[str, Any]:
        """Plain data (a ``sensitivity.json`` entry)."""
        return {
            "value": self.value,
            "df_dp": self.df_dp,
            "dE_dp": self.dE_dp,
            "dTt_dp": self.dTt_dp,
            "dJ_dp": self.dJ_dp,
            "unit": self.unit,
        }
