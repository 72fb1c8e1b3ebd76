"""Numeric evaluation of a trajectory: fine-grid samples, the accurate energy, verification.

Everything here goes through the same CasADi graphs as the NLP (``pose_function``,
``torque_function``), evaluated on many states at once. The reported f, E, Tt, J are
the NLP's own (:meth:`capaman_nlp.nlp.NLP.metrics`); this module checks them: E on the
1 kHz grid against the quadrature, and :func:`energy` integrates accurately
(Gauss-Legendre on ``DENSE`` sub-intervals per knot span) for the physics tests; the
integrand |tau alpha'| has kinks where the power changes sign, which is what limits
the node quadrature's accuracy.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .bspline import ClampedBSpline, evaluate
from .dynamics import actuator_torques
from .kinematics import param_vector, pose_function

if TYPE_CHECKING:
    from .problem import Problem

DENSE = 32            # sub-intervals per knot span for the accurate energy (~1e-6 rel.)
DENSE_NODES = 6       # Gauss-Legendre nodes per sub-interval
RATE = 1000.0         # Hz, verification grid

#: Tolerances of the verification (SI units).
TOL = {"alpha": 1e-9, "stroke": 1e-7, "torque_rel": 1e-6, "end": 1e-9, "rest": 1e-9,
       "time": 1e-9, "reach": 0.0, "energy_rel": 0.01}


@dataclass(frozen=True)
class Metrics:
    """Terms of eq. (15): f [-], E [J], Tt [s], J [rad/s^3]."""

    f: float
    E: float
    Tt: float
    J: float


def spline_of(problem: "Problem") -> ClampedBSpline:
    return ClampedBSpline(problem.trajectory.control_points, problem.trajectory.degree)


def sample(problem: "Problem", model: str, control_points: np.ndarray, travel_time: float,
           t: np.ndarray) -> dict[str, np.ndarray]:
    """States, torques [N m], power [W], platform centre P [m] and strokes s [m] at ``t`` [s].

    Returns arrays of shape (3, len(t)) (``t`` itself (len(t),); ``reach`` (2, len(t))).
    """
    a, da, dda, jerk = evaluate(spline_of(problem), control_points, travel_time, t)
    tau = actuator_torques(problem, a, da, dda, model)
    P, _, s, reach = pose_function()(a, param_vector(problem))
    return {"t": np.asarray(t, dtype=float), "alpha": a, "dalpha": da, "ddalpha": dda,
            "jerk": jerk, "tau": tau, "power": tau * da, "P": np.array(P), "s": np.array(s),
            "reach": np.array(reach)}


def fine_grid(travel_time: float, rate: float = RATE) -> np.ndarray:
    """Times 0, 1/rate, ... and Tt itself [s]."""
    t = np.arange(0.0, travel_time, 1.0 / rate)
    return np.append(t, travel_time) if travel_time - t[-1] > 1e-12 else t


def work_integrand(power: np.ndarray, mode: str) -> np.ndarray:
    """The integrand of E for ``objective.energy``: |p|, max(p, 0) or p [W]."""
    return {"absolute": np.abs(power), "positive": np.maximum(power, 0.0), "signed": power}[mode]


def energy(problem: "Problem", model: str, control_points: np.ndarray, travel_time: float,
           mode: str | None = None) -> float:
    """Accurate E [J]: absolute, positive or signed actuator work (``objective.energy``)."""
    mode = problem.objective.energy if mode is None else mode
    spline = spline_of(problem)
    x, w = np.polynomial.legendre.leggauss(DENSE_NODES)
    edges = np.linspace(0.0, 1.0, spline.spans * DENSE + 1)
    h = np.diff(edges)
    u = (edges[:-1, None] + h[:, None] * (x + 1) / 2).ravel()
    wu = (h[:, None] * w / 2).ravel()
    p = sample(problem, model, control_points, travel_time, u * travel_time)["power"]
    return float(travel_time * np.sum(work_integrand(p, mode).sum(axis=0) * wu))


def max_jerk(problem: "Problem", control_points: np.ndarray, travel_time: float) -> float:
    """J = max_i,t |alpha_i'''| [rad/s^3], exact per knot span (cubic)."""
    d3 = spline_of(problem).span_jerk_matrix()
    return float(np.max(np.abs(np.asarray(control_points) @ d3.T))) / travel_time ** 3


@dataclass
class Verification:
    """Largest violation of each requirement on the fine grid (0 when satisfied), SI units.

    ``violated`` lists the names of the requirements beyond tolerance.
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
    violated: list[str] = field(default_factory=list)
    worst: dict[str, list[float]] = field(default_factory=dict)   # per leg: alpha, stroke, torque

    @property
    def ok(self) -> bool:
        return not self.violated

    def to_dict(self) -> dict:
        return asdict(self)


def _excess(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(3,) largest amount by which each row of v leaves [lo, hi] (0 inside)."""
    return np.maximum(np.max(v - hi[:, None], axis=1), np.max(lo[:, None] - v, axis=1)).clip(min=0)


def verify(problem: "Problem", model: str, control_points: np.ndarray, travel_time: float,
           energy_quadrature: float, rate: float = RATE) -> Verification:
    """Check every limit and end condition on a ``rate`` grid; compare E there to the
    NLP's quadrature value (relative difference must be within ``TOL['energy_rel']``)."""
    S = sample(problem, model, control_points, travel_time, fine_grid(travel_time, rate))
    lim = problem.alpha_limits_rad
    ex_a = _excess(S["alpha"], lim[:, 0], lim[:, 1])
    lo, hi = problem.geometry.stroke
    ex_s = _excess(S["s"], np.full(3, lo), np.full(3, hi))
    tl = problem.torque_limits
    ex_t = _excess(S["tau"], tl[:, 0], tl[:, 1])
    tmin, tmax = problem.limits.time
    mode = problem.objective.energy
    e_fine = float(np.trapezoid(work_integrand(S["power"], mode).sum(axis=0), S["t"]))
    scale = max(abs(e_fine), abs(energy_quadrature), 1e-300)
    jerk_fine = float(np.abs(S["jerk"]).max())
    jerk_rep = max_jerk(problem, control_points, travel_time)
    v = Verification(
        alpha_rad=float(ex_a.max()), stroke_m=float(ex_s.max()), torque_Nm=float(ex_t.max()),
        reach=float(max(0.0, -S["reach"].min())),
        time_s=float(max(tmin - travel_time, travel_time - tmax, 0.0)),
        start_rad=float(np.abs(S["alpha"][:, 0] - problem.start_rad).max()),
        end_rad=float(np.abs(S["alpha"][:, -1] - problem.end_rad).max()),
        rest_start_rad_s=float(np.abs(S["dalpha"][:, 0]).max()),
        rest_end_rad_s=float(np.abs(S["dalpha"][:, -1]).max()),
        energy_fine_grid_J=e_fine, energy_quadrature_J=float(energy_quadrature),
        energy_rel_diff=float(abs(e_fine - energy_quadrature) / scale),
        jerk_fine_grid_rad_s3=jerk_fine, jerk_reported_rad_s3=jerk_rep,
        grid_points=len(S["t"]),
        worst={"alpha_rad": ex_a.tolist(), "stroke_m": ex_s.tolist(), "torque_Nm": ex_t.tolist()})
    finite = np.abs(tl[np.isfinite(tl)])
    torque_tol = TOL["torque_rel"] * (finite.max() if finite.size else 1.0)
    checks = [("alpha", v.alpha_rad, TOL["alpha"]), ("stroke", v.stroke_m, TOL["stroke"]),
              ("torque", v.torque_Nm, torque_tol), ("reach", v.reach, TOL["reach"]),
              ("time", v.time_s, TOL["time"]), ("start", v.start_rad, TOL["end"]),
              ("end", v.end_rad, TOL["end"]), ("rest_start", v.rest_start_rad_s, TOL["rest"]),
              ("rest_end", v.rest_end_rad_s, TOL["rest"]),
              ("energy_quadrature", v.energy_rel_diff, TOL["energy_rel"]),
              # J is exact for cubics and a control-polygon bound above: never below the grid
              ("jerk", (jerk_fine - jerk_rep) / max(jerk_rep, 1e-300), 1e-9)]
    v.violated = [name for name, val, tol in checks if not val <= tol]
    return v
