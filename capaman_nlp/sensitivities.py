"""Sensitivity of the optimum to the problem's parameters and limits.

At a KKT point (x*, lambda*) of  min f(x, p)  s.t.  lbg <= g(x, p) <= ubg,  lbx <= x <= ubx,
the first-order change of the optimal value with any problem number theta, while the
active set does not change, is (envelope theorem, the NLP sensitivity of f*):

    df*/dtheta = dL/dp . dp/dtheta  -  sum_i lambda_i dB_i/dtheta,
    L = f + lambda_g^T g,   B_i = ubg_i (or ubx_i) where lambda_i > 0, lbg_i (lbx_i) where < 0.

dL/dp comes from the NLP's own CasADi graph (reverse AD at the solution); dp/dtheta and
dB/dtheta are the derivatives of the problem-to-numbers mapping (``parameter_values``,
``bounds``), taken by central differences of that mapping alone (it is at most quadratic,
e.g. the default plate inertia M r_p^2 / 8), not of re-solves. So ``masses.platform``
includes its effect through the default platform inertia and through E0, and
``limits.alpha_deg.1.0`` adds up the multipliers of every control point it bounds.
theta is in the units of the problem file (deg for angles).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .exceptions import ProblemError
from .nlp import bounds, parameter_values

if TYPE_CHECKING:
    from .problem import Problem
    from .solver import Planner, Solution

UNITS = {"masses": "kg", "geometry": "m", "platform_inertia": "kg m^2", "gravity": "m/s^2",
         "objective": "1", "limits.time": "s", "limits.alpha_deg": "deg", "limits.torque": "N m",
         "trajectory.initial_time": "s", "trajectory.start_deg": "deg", "trajectory.end_deg": "deg",
         "epsilon.jerk": "rad/s^3", "epsilon.time": "s"}


@dataclass(frozen=True)
class Sensitivity:
    """df*/dtheta of one problem number theta (dotted key), with its value and unit."""

    key: str
    value: float
    df_dp: float
    unit: str

    @property
    def elasticity(self) -> float:
        """Relative change of f* per relative change of theta (theta / f* df*/dtheta)."""
        return self.value * self.df_dp

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "df_dp": self.df_dp, "unit": self.unit}


def unit_of(key: str) -> str:
    best = max((k for k in UNITS if key == k or key.startswith(k + ".")), key=len, default="")
    return UNITS.get(best, "")


def value_of(problem: "Problem", key: str) -> float:
    """The number at dotted ``key`` of the resolved problem (``problem.to_dict()``)."""
    node: Any = problem.to_dict()
    try:
        for part in key.split("."):
            node = node[int(part)] if isinstance(node, list) else node[part]
    except (KeyError, IndexError, ValueError, TypeError):
        raise ProblemError(key, None, "no such problem key") from None
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ProblemError(key, node, "is not a number")
    return float(node)


def default_keys(problem: "Problem") -> list[str]:
    """Every number a study may vary: masses, lengths, inertia, gravity, weights, T0, limits."""
    keys = [f"masses.{k}" for k in ("platform", "crank", "coupler", "bar", "payload")]
    keys += [f"geometry.{k}" for k in ("a", "b", "h", "r_p", "r_b")] + ["geometry.stroke.0", "geometry.stroke.1"]
    keys += [f"platform_inertia.{i}" for i in range(3)] + ["gravity", "trajectory.initial_time"]
    keys += [f"objective.weights.{i}" for i in range(3)] + ["limits.time.0", "limits.time.1"]
    keys += [f"limits.alpha_deg.{i}.{j}" for i in range(3) for j in range(2)]
    if problem.limits.torque is not None:
        keys += [f"limits.torque.{i}.{j}" for i in range(3) for j in range(2)]
    return keys


class SensitivityModel:
    """dL/dp at a solution, for one planner (the Function is built once)."""

    def __init__(self, planner: "Planner") -> None:
        nlp = planner.nlp
        self.planner = planner
        lam = ca.MX.sym("lam_g", nlp.g.shape[0])
        lag = nlp.f + ca.dot(lam, nlp.g)
        self.grad_p = ca.Function("grad_p_lagrangian", [nlp.x, nlp.p, lam], [ca.gradient(lag, nlp.p)])

    def _numbers(self, problem: "Problem") -> list[np.ndarray]:
        nlp = self.planner.nlp
        return [parameter_values(problem, nlp.params),
                *bounds(problem, nlp.blocks, nlp.groups, nlp.scales)]

    def of(self, sol: "Solution", keys: list[str] | None = None) -> list[Sensitivity]:
        """Sensitivities of ``sol``'s optimum to ``keys`` (default: :func:`default_keys`)."""
        if sol.kkt is None:
            raise ProblemError("solution", sol.status, "has no KKT data (not an IPOPT solution)")
        problem, kkt = sol.problem, sol.kkt
        keys = default_keys(problem) if keys is None else keys
        lam_x, lam_g = self._clean(kkt["lam_x"], kkt["lam_g"])
        dLdp = np.array(self.grad_p(kkt["x"], kkt["p"], lam_g)).ravel()
        out = []
        for key in keys:
            v = value_of(problem, key)
            h = 1e-6 * max(abs(v), 1e-2)
            plus, minus, width = self._shifted(problem, key, v, h)
            with np.errstate(invalid="ignore"):      # inf - inf where a limit is absent
                dp, dlbx, dubx, dlbg, dubg = ((a - b) / width for a, b in zip(plus, minus))
            bound_x = np.where(lam_x > 0, dubx, dlbx)
            bound_g = np.where(lam_g > 0, dubg, dlbg)
            # inf - inf of an absent limit is nan: it cannot bind (lambda = 0 there)
            bx = np.where(lam_x != 0, bound_x, 0.0)
            bg = np.where(lam_g != 0, bound_g, 0.0)
            d = float(dLdp @ dp - np.nansum(lam_x * bx) - np.nansum(lam_g * bg))
            out.append(Sensitivity(key=key, value=v, df_dp=d, unit=unit_of(key)))
        return out

    def _clean(self, lam_x: np.ndarray, lam_g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Multipliers with the interior-point residue of inactive inequalities (|lambda|
        ~ mu / slack, about 1e-10 here) set to exactly zero; equality rows untouched."""
        from .solver import ACTIVE_TOL
        g = self.planner.nlp.groups
        lam_x = np.where(np.abs(lam_x) > ACTIVE_TOL, lam_x, 0.0)
        lam_g = lam_g.copy()
        for group in ("jerk", "torque", "stroke", "reach"):
            sl = g.slice(group)
            lam_g[sl] = np.where(np.abs(lam_g[sl]) > ACTIVE_TOL, lam_g[sl], 0.0)
        return lam_x, lam_g

    def _shifted(self, problem: "Problem", key: str, v: float, h: float):
        """Numbers of the problem at v + h and v - h (one-sided where one is invalid)."""
        def at(x):
            try:
                return self._numbers(problem.replace({key: x}))
            except ProblemError:
                return None
        plus, minus = at(v + h), at(v - h)
        if plus is not None and minus is not None:
            return plus, minus, 2 * h
        here = self._numbers(problem)
        if plus is not None:
            return plus, here, h
        if minus is not None:
            return here, minus, h
        raise ProblemError(key, v, "cannot be moved either way without making the problem invalid")


def sensitivity(problem: "Problem", model: str = "complete", keys: list[str] | None = None,
                **solve_kw: Any) -> tuple["Solution", list[Sensitivity]]:
    """Solve ``problem`` and return (solution, df*/dtheta for ``keys``).

    ``solve_kw`` go to :func:`capaman_nlp.solve` (for example ``start="initial"``).
    """
    from .plan import solve_with_planner
    if solve_kw.get("solver", "ipopt") != "ipopt":
        raise ProblemError("solver", solve_kw["solver"], "sensitivities need IPOPT's multipliers")
    for key in keys or []:
        value_of(problem, key)           # a bad key is an input error, before any solve
    planner, sol = solve_with_planner(problem, model, **solve_kw)
    if sol.kkt is None:          # the GA's plan was kept: take IPOPT's KKT point from there
        sol = planner.solve(sol.problem, guess=(sol.control_points, sol.travel_time))
    return sol, SensitivityModel(planner).of(sol, keys)


def binding_limits(sens: list[Sensitivity]) -> list[dict[str, Any]]:
    """The limits whose multipliers are not zero, said as a researcher reads them."""
    out = []
    for s in sens:
        if not s.key.startswith(("limits.", "geometry.stroke")) or abs(s.df_dp) < 1e-9:
            continue
        lower = s.key.endswith(".0")
        direction = "lowering" if lower else "raising"
        out.append({"key": s.key, "value": s.value, "unit": s.unit, "df_dp": s.df_dp,
                    "reading": f"{s.key} = {s.value:g} {s.unit} binds: {direction} it by 1 {s.unit} "
                               f"changes f* by {(-1 if lower else 1) * s.df_dp:+.4g}"})
    return out


def sensitivity_markdown(sol: "Solution", sens: list[Sensitivity]) -> str:
    """The binding limits in words, then every df*/dtheta with its elasticity."""
    lines = [f"# Sensitivity of the optimum: {sol.problem.name}, {sol.model} model", "",
             f"f* = {sol.optimal.f:.6f} ({sol.status}); first-order, valid while the active set "
             "does not change.", "", "## Binding limits", ""]
    bind = binding_limits(sens)
    lines += [f"- {b['reading']}" for b in bind] or ["- none: no limit binds at this optimum"]
    lines += ["", "## df*/dtheta", "", "| parameter | value | unit | df*/dtheta [1/unit] | elasticity [-] |",
              "| :-- | --: | :-- | --: | --: |"]
    for s in sens:
        el = s.elasticity / sol.optimal.f if sol.optimal.f else float("nan")
        lines.append(f"| {s.key} | {s.value:.6g} | {s.unit} | {s.df_dp:.6g} | {el:.4g} |")
    lines += ["", "Elasticity: (theta / f*) df*/dtheta, the % change of f* per % change of theta.",
              "Torque and stroke limits are imposed at the quadrature nodes and knots; their "
              "multipliers are those of the node constraints."]
    return "\n".join(lines) + "\n"


def write_sensitivity(sol: "Solution", sens: list[Sensitivity], directory: Any) -> str:
    """Write sensitivity.json, sensitivity.md, sensitivity.png and the solution files."""
    from pathlib import Path

    from .results import atomic_dir, dump_json, solution_dict

    text = sensitivity_markdown(sol, sens)
    with atomic_dir(Path(directory)) as tmp:
        data = {"problem": sol.problem.to_dict(), "model": sol.model, "status": sol.status,
                "f": sol.optimal.f, "parameters": {s.key: s.to_dict() for s in sens},
                "binding": binding_limits(sens), "active_constraints": sol.active_constraints,
                "method": "envelope theorem at the IPOPT solution: dL/dp . dp/dtheta - lambda . dbound/dtheta"}
        (tmp / "sensitivity.json").write_text(dump_json(data))
        (tmp / "solution.json").write_text(dump_json(solution_dict(sol)))
        (tmp / "sensitivity.md").write_text(text)
        _bar_chart(sol, sens, tmp / "sensitivity.png")
    return text


def _bar_chart(sol: "Solution", sens: list[Sensitivity], path: Any) -> None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    items = [(s.key, s.elasticity / sol.optimal.f) for s in sens if s.value != 0 and abs(s.df_dp) > 1e-12]
    items.sort(key=lambda kv: abs(kv[1]))
    fig = Figure(figsize=(7.0, 0.28 * max(len(items), 4) + 1.2))
    ax = fig.subplots()
    ax.barh([k for k, _ in items], [v for _, v in items], color=["tab:red" if v > 0 else "tab:blue" for _, v in items])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("elasticity of f*: (theta / f*) df*/dtheta [-]")
    ax.set_title(f"Sensitivity of f* = {sol.optimal.f:.4f}, {sol.problem.name}, {sol.model} model", fontsize=9)
    ax.tick_params(axis="y", labelsize=7)
    ax.grid(alpha=0.3, axis="x")
    fig.subplots_adjust(left=0.32, right=0.97, top=0.94, bottom=0.08)
    fig.savefig(path, dpi=100)
