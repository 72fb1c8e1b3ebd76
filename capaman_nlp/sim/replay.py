"""Replay a plan open-loop in MuJoCo: an independent physics check (extra ``sim``).

The MJCF model is built from the solution's resolved problem (docs/replay.md): per leg a
crank hinge at A_i (qpos = alpha_i), the coupler hinged at the crank tip (qpos = -alpha_i,
it translates), the bar on a slide joint along n_i riding the coupler, and the follower
on its own hinge at D_i, its tip tied to the coupler's end by a site-based ``connect``;
the platform a free body tied to the three bar tops by site-based ``connect``s. Masses
and inertias as in docs/model.md (slender rods; the simplified model's leg bodies get
negligible mass). Equality constraints are made stiff (solimp 0.9999, solref 2 dt) and
the model is integrated with RK4 at dt = 1e-4 s, the planned torque of each step taken at
its mid-point: we measured 2e-4 deg tracking over 0.3 s that way, against ~10 deg
with MuJoCo's default softness and 0.74 deg with the torque at the start of each step.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.dynamics import actuator_torques
from ..model.kinematics import E3, N_AXES, T_AXES, U_AXES, platform_motion, platform_pose
from ..model.timeline import Timeline
from ..problem import Problem

TINY_MASS = 1e-3  # kg: the "massless" leg bodies of the simplified model's mechanism.
# MuJoCo's stiff loops need some mass in every body: at 1e-7 kg the
# replay drifted 22 deg, at 1e-4 kg 0.019 deg, at 1e-3 kg 0.0018 deg.
# Their own small torques are added to the applied ones
# (legs_torques), so the mechanism is still exactly the model.
SOLIMP = "0.9999 0.9999 0.001 0.5 2"  # stiff equality (and friction) constraints, docs/replay.md
AXIAL = 1e-13  # kg m^2 about a slender rod's own axis, about which it never turns
# (MuJoCo wants every principal moment above 1e-15)


#: MuJoCo's warnings of this process (its text, newest last, at most 100): by default MuJoCo
#: appends them to MUJOCO_LOG.TXT in the working directory, a file this program did not
#: mean to write; an unstable run is reported by the execution itself (``diverged_s``).
WARNINGS: list[str] = []


def _warning(text: str) -> None:
    WARNINGS.append(text)
    del WARNINGS[:-100]


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - exercised without the extra
        raise ProblemError(
            "engine", "mujoco", "needs the optional extra: pip install -e '.[sim]'"
        ) from exc
    if mujoco.get_mju_user_warning() is not _warning:
        mujoco.set_mju_user_warning(_warning)
    return mujoco


def _v(x: Any) -> str:
    return " ".join(f"{float(c):.17g}" for c in np.ravel(x))


def _rod(mass: float, length: float, axis: np.ndarray) -> str:
    """Fullinertia (xx yy zz xy xz yz) of a slender rod along ``axis`` about its centre."""
    I = mass * length**2 / 12.0 * (np.eye(3) - np.outer(axis, axis)) + AXIAL * np.eye(3)
    return _v([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def _drive(drives: np.ndarray | None, i: int, ref: str) -> str:
    """Joint attributes of crank i's geared motor: the reflected rotor inertia J_r N^2
    (``armature``), viscous (``damping``) and Coulomb friction (``frictionloss``, a friction
    constraint as stiff as the loops: with MuJoCo's default softness the prototype's motor
    plan drifted 0.13 deg open loop, with this 1.1e-5 deg); empty without a motor model.
    """
    if drives is None:
        return ""
    N, Jr, bv, tc = (float(drives[i, k]) for k in range(4))
    out = f' armature="{Jr * N * N!r}" damping="{bv!r}"'
    if tc > 0:
        out += f' frictionloss="{tc!r}" solreffriction="{ref}" solimpfriction="{SOLIMP}"'
    return out


def mjcf(
    problem: Problem, model: str = "complete", dt: float = 1e-4, drives: np.ndarray | None = None
) -> str:
    """MJCF text of the whole CaPaMan; qpos0 (all zeros) is alpha = 0, not a closed pose.

    ``drives``: (3, 8) motor parameters (``model.actuators.ACTUATOR_NAMES``) whose rotor
    inertia and friction act on the crank hinges (closed-loop execution); default none.
    """
    g, m = problem.geometry, problem.masses
    legs = model == "complete"
    mb, mc, mh = (m.crank, m.coupler, m.bar) if legs else (TINY_MASS,) * 3
    M = m.platform + m.payload
    ref = f"{2 * dt:.17g} 1"
    bodies, eqs, acts = [], [], []
    for i in range(3):
        n, t = N_AXES[:, i], T_AXES[:, i]
        o = g.r_b * n
        A, D = o - g.a / 2 * t, o + g.a / 2 * t
        bodies.append(f"""
    <body name="crank{i}" pos="{_v(A)}">
      <joint name="alpha{i}" type="hinge" axis="{_v(n)}"{_drive(drives, i, ref)}/>
      <inertial pos="{_v(g.b / 2 * t)}" mass="{mb!r}" fullinertia="{_rod(mb, g.b, t)}"/>
      <body name="coupler{i}" pos="{_v(g.b * t)}">
        <joint name="coupler{i}" type="hinge" axis="{_v(n)}"/>
        <inertial pos="{_v(g.a / 2 * t)}" mass="{mc!r}" fullinertia="{_rod(mc, g.a, t)}"/>
        <site name="cend{i}" pos="{_v(g.a * t)}"/>
        <body name="bar{i}" pos="{_v(g.a / 2 * t)}">
          <joint name="s{i}" type="slide" axis="{_v(n)}"/>
          <inertial pos="{_v(g.h / 2 * E3)}" mass="{mh!r}" fullinertia="{_rod(mh, g.h, E3)}"/>
          <site name="H{i}" pos="{_v(g.h * E3)}"/>
        </body>
      </body>
    </body>
    <body name="follower{i}" pos="{_v(D)}">
      <joint name="follower{i}" type="hinge" axis="{_v(n)}"/>
      <inertial pos="{_v(g.b / 2 * t)}" mass="{mb!r}" fullinertia="{_rod(mb, g.b, t)}"/>
      <site name="dtip{i}" pos="{_v(g.b * t)}"/>
    </body>""")
        eqs.append(
            f'    <connect site1="dtip{i}" site2="cend{i}" solref="{ref}" solimp="{SOLIMP}"/>'
        )
        eqs.append(f'    <connect site1="Hp{i}" site2="H{i}" solref="{ref}" solimp="{SOLIMP}"/>')
        acts.append(f'    <motor name="tau{i}" joint="alpha{i}" gear="1"/>')
    sites = "\n".join(
        f'      <site name="Hp{i}" pos="{_v(g.r_p * U_AXES[:, i])}"/>' for i in range(3)
    )
    Ixx, Iyy, Izz = problem.inertia
    return f"""<mujoco model="capaman_{problem.name}_{model}">
  <option timestep="{dt!r}" integrator="RK4" gravity="0 0 {-problem.gravity!r}">
    <flag contact="disable"/>
  </option>
  <worldbody>{"".join(bodies)}
    <body name="platform" pos="0 0 {g.b + g.h!r}">
      <freejoint name="platform"/>
      <inertial pos="0 0 0" mass="{M!r}" diaginertia="{_v([Ixx, Iyy, Izz])}"/>
{sites}
    </body>
  </worldbody>
  <equality>
{chr(10).join(eqs)}
  </equality>
  <actuator>
{chr(10).join(acts)}
  </actuator>
</mujoco>
"""


def _quat(R: np.ndarray) -> np.ndarray:
    mujoco = _mujoco()
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


class Replay:
    """A MuJoCo model of one problem, with helpers to pose it and read it back."""

    def __init__(
        self,
        problem: Problem,
        model: str = "complete",
        dt: float = 1e-4,
        drives: np.ndarray | None = None,
    ) -> None:
        mujoco = _mujoco()
        self.problem, self.model_name, self.dt = problem, model, dt
        self.xml = mjcf(problem, model, dt, drives)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        jid = lambda name: self.model.joint(name).qposadr[0]  # noqa: E731
        self.q_alpha = [jid(f"alpha{i}") for i in range(3)]
        self.q_coupler = [jid(f"coupler{i}") for i in range(3)]
        self.q_follower = [jid(f"follower{i}") for i in range(3)]
        self.q_s = [jid(f"s{i}") for i in range(3)]
        self.q_free = jid("platform")
        self.v_alpha = [self.model.joint(f"alpha{i}").dofadr[0] for i in range(3)]

    def set_state(self, alpha: np.ndarray, dalpha: np.ndarray) -> None:
        """Closed pose and consistent velocities (closed-form kinematics) at alpha [rad]."""
        mujoco = _mujoco()
        d, m = self.data, self.model
        mo = platform_motion(self.problem, alpha, dalpha, np.zeros(3))
        d.qpos[:] = 0
        d.qvel[:] = 0
        for i in range(3):
            d.qpos[self.q_alpha[i]], d.qpos[self.q_follower[i]] = alpha[i], alpha[i]
            d.qpos[self.q_coupler[i]], d.qpos[self.q_s[i]] = -alpha[i], mo["s"][i]
            d.qvel[m.joint(f"alpha{i}").dofadr[0]] = dalpha[i]
            d.qvel[m.joint(f"follower{i}").dofadr[0]] = dalpha[i]
            d.qvel[m.joint(f"coupler{i}").dofadr[0]] = -dalpha[i]
            d.qvel[m.joint(f"s{i}").dofadr[0]] = mo["ds"][i]
        k = self.q_free
        d.qpos[k : k + 3], d.qpos[k + 3 : k + 7] = mo["P"], _quat(mo["R"])
        v = m.joint("platform").dofadr[0]
        d.qvel[v : v + 3] = mo["v"]
        d.qvel[v + 3 : v + 6] = (
            mo["R"].T @ mo["omega"]
        )  # free joint: angular velocity in the body frame
        mujoco.mj_forward(m, d)

    def alpha(self) -> np.ndarray:
        """(3,) simulated crank angles [rad]."""
        return np.array([self.data.qpos[j] for j in self.q_alpha])

    def platform_position(self) -> np.ndarray:
        """(3,) simulated platform centre P [m]."""
        return np.array(self.data.qpos[self.q_free : self.q_free + 3])

    def closure_residual(self) -> float:
        """Largest distance [m] between the sites that the equality constraints tie."""
        d = self.data
        pairs = [(f"dtip{i}", f"cend{i}") for i in range(3)] + [
            (f"Hp{i}", f"H{i}") for i in range(3)
        ]
        return float(max(np.linalg.norm(d.site(a).xpos - d.site(b).xpos) for a, b in pairs))


@dataclass
class ReplayResult:
    """Tracking of a replay: per-leg max |alpha_sim - alpha_plan| [deg], of P [mm], closure [m]."""

    model: str
    torques: str
    dt: float
    steps: int
    alpha_error_deg: list[float]
    platform_error_mm: float
    closure_residual_m: float
    t: np.ndarray
    alpha_sim: np.ndarray
    alpha_plan: np.ndarray

    def summary(self) -> dict[str, Any]:
        """Plain data of the replay (no time series)."""
        d = asdict(self)
        for k in ("t", "alpha_sim", "alpha_plan"):
            d.pop(k)
        d["max_alpha_error_deg"] = max(self.alpha_error_deg)
        return d


def legs_torques(problem: Problem, a: np.ndarray, da: np.ndarray, dda: np.ndarray) -> np.ndarray:
    """(3, N) torques [N m] that the simplified mechanism's TINY_MASS leg bodies need."""
    tiny = problem.replace(
        {"masses.crank": TINY_MASS, "masses.coupler": TINY_MASS, "masses.bar": TINY_MASS}
    )
    return actuator_torques(tiny, a, da, dda, "complete") - actuator_torques(
        tiny, a, da, dda, "simplified"
    )


def replay(
    problem: Problem,
    control_points: np.ndarray,
    travel_time: float,
    model: str = "complete",
    torque_model: str | None = None,
    dt: float = 1e-4,
    record_every: int = 10,
    path: Timeline | None = None,
) -> ReplayResult:
    """Apply the planned torques open-loop to the MuJoCo model of ``model`` and compare.

    Args:
        torque_model: the dynamic model whose torques are applied (default ``model``);
            pass ``"simplified"`` with ``model="complete"`` to replay a wrong model.
        dt: time step [s]; the torque of each step is the plan's at the step's mid-point.
        path: a task's plan (segments and dwells, :class:`~capaman_nlp.model.timeline.Timeline`);
            default: the single move of ``control_points`` (3, n) and ``travel_time`` [s].
            A task is replayed open loop segment by segment (and dwell by dwell), each from
            the plan's state where it starts: the mechanism's free motion is unstable (a
            round-off error doubles about every 50 ms on the prototype), so one open-loop run
            over a whole cycle would measure that growth, not the plan.
    """
    mujoco = _mujoco()
    torque_model = torque_model or model
    sim = Replay(problem, model, dt)
    path = path or Timeline.of(control_points, travel_time, problem.trajectory.degree)
    travel_time = path.total
    steps = int(round(travel_time / dt))
    mid = (np.arange(steps) + 0.5) * travel_time / steps
    a, da, dda, _ = path.states(mid)
    tau = actuator_torques(problem, a, da, dda, torque_model)  # (3, steps), N m
    if model == "simplified":
        tau = tau + legs_torques(problem, a, da, dda)
    sim.model.opt.timestep = travel_time / steps  # land on Tt exactly
    rec = np.arange(0, steps + 1, record_every)
    if rec[-1] != steps:
        rec = np.append(rec, steps)
    t_rec = rec * travel_time / steps
    plan = path.states(t_rec)[0]
    P_plan = np.array([platform_pose(problem, plan[:, k])[0] for k in range(len(t_rec))])
    a0 = path.states(np.array([0.0]))
    sim.set_state(a0[0][:, 0], a0[1][:, 0])
    sim_alpha, sim_P, closure = [sim.alpha()], [sim.platform_position()], sim.closure_residual()
    k_rec = 1
    starts = np.concatenate([path.arrivals, path.starts])
    anchors = {int(round(t / travel_time * steps)) for t in starts} - {0, steps}
    for k in range(steps):
        if k in anchors:  # a segment or dwell starts: from the plan's state
            st = path.states(np.array([k * travel_time / steps]))
            sim.set_state(st[0][:, 0], st[1][:, 0])
        sim.data.ctrl[:] = tau[:, k]
        mujoco.mj_step(sim.model, sim.data)
        closure = max(closure, sim.closure_residual()) if (k + 1) % record_every == 0 else closure
        if k_rec < len(rec) and k + 1 == rec[k_rec]:
            sim_alpha.append(sim.alpha())
            sim_P.append(sim.platform_position())
            k_rec += 1
    closure = max(closure, sim.closure_residual())
    alpha_sim, P_sim = np.array(sim_alpha).T, np.array(sim_P)
    err = np.degrees(np.abs(alpha_sim - plan)).max(axis=1)
    return ReplayResult(
        model=model,
        torques=torque_model,
        dt=travel_time / steps,
        steps=steps,
        alpha_error_deg=err.tolist(),
        platform_error_mm=float(1e3 * np.linalg.norm(P_sim - P_plan, axis=1).max()),
        closure_residual_m=closure,
        t=t_rec,
        alpha_sim=alpha_sim,
        alpha_plan=plan,
    )
