r"""Mutation pass: are the package's checks themselves checked?

Each mutant is a one-line bug, written as ``(file, exact original line, replacement)``.
The script copies the repository to a temporary folder, applies one mutant at a time to
that copy (never to this checkout), runs a chosen part of the test suite there with the
project's interpreter and ``PYTHONPATH`` on the copy, and reports a table: mutant,
file:line, killed / survived / not applicable, time; then the kill ratio. A mutant whose
original line is not found exactly once (the code changed) is reported "not
applicable" rather than silently mutating something else.

Each mutant costs at most one run of the suite (``-x``: a killed one usually stops within
seconds, a survivor runs it all), after one run of the unmutated copy. Run it from the
repository root, one at a time (it runs one pytest at a time itself)::

    .venv/bin/python benchmarks/mutation.py                  # every mutant, default suite
    .venv/bin/python benchmarks/mutation.py --list           # the mutants and where they apply
    .venv/bin/python benchmarks/mutation.py --only verify-torque-tol-x1000 \
        --only ga-elitism-default-off
    .venv/bin/python benchmarks/mutation.py --tests tests/test_verification.py
    .venv/bin/python benchmarks/mutation.py --source head --with tests/test_new.py
    .venv/bin/python benchmarks/mutation.py --logs /tmp/mutation-logs   # pytest's output per run

``--source worktree`` (the default) copies the working tree as it is; ``--source head``
copies ``git archive HEAD`` plus the working-tree files named by ``--with`` (a test being
written is tried against committed code while the package is being edited).

The unmutated copy is run first: if the suite does not pass there, nothing is reported
(exit 2). Exit status 1 when any applicable mutant survives, else 0.
"""

from __future__ import annotations

import argparse
import ast
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON = ROOT / ".venv" / "bin" / "python"
TIMEOUT_S = 1200.0  # a mutant that makes the suite hang is killed by the timeout


@dataclass(frozen=True)
class Mutant:
    """A one-line bug: in ``path``, the line whose stripped text is ``original`` becomes
    ``replacement`` (indented as the original); with ``within``, only the lines of the
    function of that name are searched (for a line that occurs in other functions too).
    """

    name: str
    path: str
    original: str
    replacement: str
    why: str
    within: str = ""


MUTANTS = [
    # --- the three that survived the first pass
    Mutant(
        "verify-torque-tol-x1000",
        "capaman_nlp/planning/verify.py",
        "LIMIT_REL = 1e-6",
        "LIMIT_REL = 1e-3",
        "fine-grid limit tolerance 1000x looser",
    ),
    Mutant(
        "payload-nonneg-dropped",
        "capaman_nlp/problem/sections.py",
        'number("masses.payload", self.payload, nonneg=True, high=MAX_MASS, unit="kg"),',
        'number("masses.payload", self.payload, nonneg=False, high=MAX_MASS, unit="kg"),',
        "a negative payload is accepted",
    ),
    Mutant(
        "verify-limit-tol-of-largest-leg",
        "capaman_nlp/planning/verify.py",
        "tol = np.maximum(LIMIT_REL * np.abs(np.where(np.isfinite(bound), bound, 0.0)), "
        "LIMIT_FLOOR)",
        "tol = np.maximum(LIMIT_REL * np.abs(np.where(np.isfinite(bound), bound, 0.0)).max(), "
        "LIMIT_FLOOR)",
        "a leg's limit checked with a tolerance relative to the largest bound of any leg",
    ),
    Mutant(
        "verify-smooth-ends-dropped",
        "capaman_nlp/planning/verify.py",
        'out.append(("smooth_ends", max(steps_at_rest, default=0.0), TOL["rest"]))',
        "pass",
        "an acceleration step at the ends passes verification of a smooth-ends problem",
    ),
    Mutant(
        "ga-elitism-default-off",
        "capaman_nlp/planning/ga.py",
        "elitism: bool = True",
        "elitism: bool = False",
        "GASettings() without elitism",
    ),
    Mutant(
        "ga-elitism-branch-off",
        "capaman_nlp/planning/ga.py",
        "if self.settings.elitism and _better_than(best_f, best_v, f[order[0]], v[order[0]]):",
        "if False and self.settings.elitism and _better_than(best_f, best_v, f[order[0]], "
        "v[order[0]]):",
        "the elitism step never runs",
    ),
    # --- planning
    Mutant(
        "ga-feasibility-first",
        "capaman_nlp/planning/ga.py",
        "return v1 <= 0",
        "return v2 <= 0",
        "an infeasible individual beats a feasible one (elitism, heuristic crossover)",
    ),
    Mutant(
        "verify-stroke-dropped",
        "capaman_nlp/planning/verify.py",
        '("stroke", v.stroke_m, TOL["stroke"]),',
        "# the stroke check dropped",
        "the stroke limit is never checked on the fine grid",
    ),
    Mutant(
        "verify-time-upper-dropped",
        "capaman_nlp/planning/verify.py",
        "time_s=float(max(tmin - travel_time, travel_time - tmax, 0.0)),",
        "time_s=float(max(tmin - travel_time, 0.0)),",
        "a travel time above limits.time passes verification",
    ),
    # --- transcription
    Mutant(
        "nlp-jerk-epigraph-one-sided",
        "capaman_nlp/transcription/build.py",
        '"jerk": (2 * 3, S * (n - 3), ca.vertcat(rowmajor(jerk - Jv), rowmajor(-jerk - Jv))),',
        '"jerk": (2 * 3, S * (n - 3), ca.vertcat(rowmajor(jerk - Jv), rowmajor(jerk - Jv))),',
        "J bounds only positive jerks (J >= max jerk instead of max |jerk|)",
    ),
    Mutant(
        "energy-positive-coeffs",
        "capaman_nlp/transcription/parameters.py",
        'ENERGY_COEFFS = {"absolute": (1.0, 1.0), "positive": (1.0, 0.0), "signed": (1.0, -1.0)}',
        'ENERGY_COEFFS = {"absolute": (1.0, 1.0), "positive": (0.0, 1.0), "signed": (1.0, -1.0)}',
        "energy 'positive' integrates the braking work instead",
    ),
    Mutant(
        "stroke-node-bounds-dropped",
        "capaman_nlp/transcription/parameters.py",
        'ubg[groups.slice("stroke")] = np.tile(np.repeat(strokes[:, 1], per), 3) / np.repeat(',
        'ubg[groups.slice("stroke")] = np.inf / np.repeat(',
        "the NLP ignores geometry.stroke",
    ),
    # --- model
    Mutant(
        "dynamics-gravity-sign",
        "capaman_nlp/model/dynamics.py",
        "return ca.mtimes(ca.jacobian(r, q).T, m * (acc + g * ca.DM(E3)))",
        "return ca.mtimes(ca.jacobian(r, q).T, m * (acc - g * ca.DM(E3)))",
        "gravity pulls upwards",
    ),
    Mutant(
        "bspline-span-off-by-one",
        "capaman_nlp/model/bspline.py",
        "span = t[off + k + degree + 1] - t[off + k + 1]",
        "span = t[off + k + degree + 1] - t[off + k]",
        "derivative map uses the wrong knot span",
    ),
    Mutant(
        "kinematics-tilt-w2",
        "capaman_nlp/model/kinematics.py",
        "w2 = (z[1] - z[2]) / (np.sqrt(3.0) * rp)",
        "w2 = (z[1] - z[2]) / (np.sqrt(2.0) * rp)",
        "wrong tilt component of the platform normal",
    ),
    Mutant(
        "fine-grid-drops-end",
        "capaman_nlp/model/sampling.py",
        "return np.append(t, travel_time) if travel_time - t[-1] > 1e-12 else t",
        "return t",
        "the verification grid misses t = Tt",
    ),
    # --- problem
    Mutant(
        "inertia-triangle-clause",
        "capaman_nlp/problem/problem.py",
        "if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:",
        "if ixx + iyy < izz or iyy + izz < ixx:",
        "one triangle inequality of the platform inertia is not checked",
    ),
    Mutant(
        "interval-allows-lo-equal-hi",
        "capaman_nlp/problem/checks.py",
        "if not lo < hi:",
        "if not lo <= hi:",
        "an empty interval [x, x] is accepted",
    ),
    Mutant(
        "control-points-minimum",
        "capaman_nlp/problem/sections.py",
        "max(2 * m + 1, deg + 1),",
        "max(2 * m + 1, deg),",
        "degree + 1 control points are not required for degree > 3",
    ),
    Mutant(
        "weights-all-zero",
        "capaman_nlp/problem/sections.py",
        "if sum(w) <= 0.0:",
        "if sum(w) < 0.0:",
        "objective.weights [0, 0, 0] is accepted",
    ),
    Mutant(
        "file-rule-t0-upper",
        "capaman_nlp/problem/reader.py",
        "if not tmin <= t0 <= tmax:",
        "if not tmin <= t0:",
        "a problem file's T0 above limits.time is accepted",
    ),
    Mutant(
        "number-low-bound-halved",
        "capaman_nlp/problem/checks.py",
        "if low is not None and x < low:",
        "if low is not None and x < 0.5 * low:",
        "lengths and masses down to half their physical minimum are accepted",
    ),
    # --- motors (issue: actuators) and tasks (issue: waypoints)
    Mutant(
        "actuators-rotor-reflected-once",
        "capaman_nlp/model/actuators.py",
        "rotor = Jr * N * N * ddalpha",
        "rotor = Jr * N * ddalpha",
        "the rotor inertia is reflected to the crank with N instead of N^2",
    ),
    Mutant(
        "actuators-regeneration-sign",
        "capaman_nlp/model/actuators.py",
        "return np.maximum(power, 0.0) + eta * np.minimum(power, 0.0)",
        "return np.maximum(power, 0.0) - eta * np.minimum(power, 0.0)",
        "regenerated braking energy is charged instead of returned",
    ),
    Mutant(
        "segments-fly-acceleration-units",
        "capaman_nlp/transcription/segments.py",
        "p2 = (a * T**2 - b2[i[0]] * p0 - b2[i[1]] * p1) / b2[i[2]]",
        "p2 = (a * T - b2[i[0]] * p0 - b2[i[1]] * p1) / b2[i[2]]",
        "a fly-through point's acceleration scaled by T, not T^2: C2 breaks between segments of "
        "unequal times",
    ),
    Mutant(
        "numbers-window-lower-dropped",
        "capaman_nlp/transcription/parameters.py",
        'lbg[groups.slice("window")] = [pt.window[0] for pt in pts]',
        'lbg[groups.slice("window")] = [-np.inf for pt in pts]',
        "a waypoint's earliest passage time is ignored",
    ),
    # --- issue 21, item 4: the newer code. Tasks: the fine-grid task checks (verify_task)
    Mutant(
        "task-continuity-one-side-with-itself",
        "capaman_nlp/planning/verify_task.py",
        "float(np.abs(left[d] - right[d]).max() / max(1.0, float(np.abs(left[d]).max())))",
        "float(np.abs(left[d] - left[d]).max() / max(1.0, float(np.abs(left[d]).max())))",
        "continuity compares one side of a fly-through point with itself: every jump passes",
    ),
    Mutant(
        "task-continuity-rate-only",
        "capaman_nlp/planning/verify_task.py",
        "for d in (1, 2)",
        "for d in (1,)",
        "an acceleration jump at a fly-through point passes",
    ),
    Mutant(
        "task-continuity-not-relative",
        "capaman_nlp/planning/verify_task.py",
        "float(np.abs(left[d] - right[d]).max() / max(1.0, float(np.abs(left[d]).max())))",
        "float(np.abs(left[d] - right[d]).max() / max(1e3, float(np.abs(left[d]).max())))",
        "continuity relative to max(1e3, |v|): a jump of 1e-9 x 1e3 passes",
    ),
    Mutant(
        "task-stop-rate-only",
        "capaman_nlp/planning/verify_task.py",
        "stop, *(float(np.abs(s[d]).max()) for s in (left, right) for d in range(1, need))",
        "stop, *(float(np.abs(s[d]).max()) for s in (left, right) for d in range(1, 2))",
        "an acceleration at a stop with smooth ends (v = a = 0) passes",
    ),
    Mutant(
        "task-window-lower-unchecked",
        "capaman_nlp/planning/verify_task.py",
        "window = max(window, lo - arrive[j], arrive[j] - hi, 0.0)",
        "window = max(window, arrive[j] - hi, 0.0)",
        "a point reached before its passage window passes verification",
    ),
    Mutant(
        "task-window-upper-unchecked",
        "capaman_nlp/planning/verify_task.py",
        "window = max(window, lo - arrive[j], arrive[j] - hi, 0.0)",
        "window = max(window, lo - arrive[j], 0.0)",
        "a point reached after its passage window passes verification",
    ),
    Mutant(
        "task-wrap-position-only",
        "capaman_nlp/planning/verify_task.py",
        "for d in range(3)",
        "for d in range(1)",
        "a cycle whose end rate and acceleration differ from its start's passes",
    ),
    Mutant(
        "task-wrap-no-acceleration",
        "capaman_nlp/planning/verify_task.py",
        "for d in range(3)",
        "for d in range(2)",
        "a cycle whose end acceleration differs from its start's passes",
    ),
    Mutant(
        "task-platform-target-tol-x10",
        "capaman_nlp/planning/verify_task.py",
        '"waypoint_m": 1e-6,',
        '"waypoint_m": 1e-5,',
        "a stop 2-10 um off its platform target passes",
    ),
    # tasks: segments in the decision vector, the task's time axis, the hull bounds
    Mutant(
        "segments-junction-rate-unscaled",
        "capaman_nlp/transcription/segments.py",
        "out[:, 2 * j] = control_points[k] @ b1 / times[k]",
        "out[:, 2 * j] = control_points[k] @ b1",
        "a junction rate read off the control points in rad per unit u, not rad/s",
    ),
    Mutant(
        "segments-junction-acceleration-once",
        "capaman_nlp/transcription/segments.py",
        "out[:, 2 * j + 1] = control_points[k] @ b2 / times[k] ** 2",
        "out[:, 2 * j + 1] = control_points[k] @ b2 / times[k]",
        "a junction acceleration scaled by 1/T, not 1/T^2: pack then unpack moves the plan",
    ),
    Mutant(
        "segments-fly-rate-unscaled",
        "capaman_nlp/transcription/segments.py",
        "p1 = (v * T - b1[i[0]] * p0) / b1[i[1]]",
        "p1 = (v - b1[i[0]] * p0) / b1[i[1]]",
        "a fly-through end's second control point from v, not v T",
    ),
    Mutant(
        "segments-hull-misses-arrival-p2",
        "capaman_nlp/transcription/segments.py",
        "cols += [cp[:, n - 3], cp[:, n - 2]]",
        "cols += [cp[:, n - 2]]",
        "the third control point before a fly-through point is left out of the crank box",
    ),
    Mutant(
        "segments-wrap-own-junction",
        "capaman_nlp/transcription/segments.py",
        "junction.append(junction[0])  # the wrap: the start's junction",
        "junction.append(len(index))",
        "a cycle flying through its start gets a second, unread junction state at its end",
    ),
    Mutant(
        "path-arrival-dwell-shifted",
        "capaman_nlp/model/timeline.py",
        "return np.concatenate([[0.0], np.cumsum(self.times + self.dwells[:-1])])",
        "return np.concatenate([[0.0], np.cumsum(self.times + self.dwells[1:])])",
        "a point's arrival counts its own dwell (windows and waypoint times late)",
    ),
    Mutant(
        "path-segment-starts-skip-dwell",
        "capaman_nlp/model/timeline.py",
        "return np.concatenate([[0.0], np.cumsum(times + dwells[:-1])])[:-1] + dwells[:-1]",
        "return np.concatenate([[0.0], np.cumsum(times + dwells[:-1])])[:-1]",
        "a segment starts when its first point is reached, before the dwell there",
    ),
    Mutant(
        "numbers-hull-lower-dropped",
        "capaman_nlp/transcription/parameters.py",
        'lbg[groups.slice("hull")] = np.repeat(lim[:, 0], cols)',
        'lbg[groups.slice("hull")] = -np.inf',
        "derived control points may go below the crank box",
    ),
    Mutant(
        "numbers-window-upper-dropped",
        "capaman_nlp/transcription/parameters.py",
        'ubg[groups.slice("window")] = [pt.window[1] for pt in pts]',
        'ubg[groups.slice("window")] = [np.inf for pt in pts]',
        "a waypoint's latest passage time is ignored by the NLP",
    ),
    # motors: the exact Coulomb sign of sampled outputs, the NLP's motor terms
    Mutant(
        "actuators-rest-threshold-ignored",
        "capaman_nlp/model/actuators.py",
        "return np.sign(v) * (np.abs(v) > REST_SPEED)",
        "return np.sign(v)",
        "round-off of a rate that is zero switches full Coulomb friction on",
    ),
    Mutant(
        "actuators-rest-threshold-1e-7",
        "capaman_nlp/model/actuators.py",
        "REST_SPEED = 1e-9  # rad/s: below it a crank is at rest for the exact Coulomb sign",
        "REST_SPEED = 1e-7",
        "a crank moving at 1e-8 rad/s counted at rest: its Coulomb friction dropped",
    ),
    Mutant(
        "actuators-coulomb-always-smoothed",
        "capaman_nlp/model/actuators.py",
        "coulomb = tc * friction_sign(dalpha, eps, exact)",
        "coulomb = tc * friction_sign(dalpha, eps)",
        "the exact flag is ignored: outputs and checks use the NLP's smoothed Coulomb sign",
    ),
    Mutant(
        "actuators-back-emf-without-gear",
        "capaman_nlp/model/actuators.py",
        "voltage = kt * N * dalpha + R * current",
        "voltage = kt * dalpha + R * current",
        "the back-EMF from the crank rate instead of the motor rate",
    ),
    Mutant(
        "sampling-motors-smoothed",
        "capaman_nlp/model/sampling.py",
        "motor = None if act is None else motor_quantities(act, tau, da, dda, exact=True)",
        "motor = None if act is None else motor_quantities(act, tau, da, dda, exact=False)",
        "sampled current, voltage and motor torque with the smoothed Coulomb sign",
    ),
    Mutant(
        "motors-energy-always-electrical",
        "capaman_nlp/transcription/motors.py",
        'p_energy = power + electric * (q["power"] - power)',
        'p_energy = q["power"]',
        "a mechanical energy mode with motors integrates the electrical power",
    ),
    Mutant(
        "motors-groups-one-scale",
        "capaman_nlp/transcription/motors.py",
        "return p_energy, {g: per_leg(q[g], scales[g]) for g in MOTOR_GROUPS}",
        'return p_energy, {g: per_leg(q[g], scales["current"]) for g in MOTOR_GROUPS}',
        "voltage and motor torque rows scaled by the current's scale: their limits land elsewhere",
    ),
    # sensitivities: df*/d(limit) of the binding limits and the envelope theorem
    Mutant(
        "active-voltage-not-a-magnitude",
        "capaman_nlp/planning/active.py",
        '_MAGNITUDES = ("velocity", "acceleration", "jerk_limit", "current", "voltage", '
        '"motor_torque")',
        '_MAGNITUDES = ("velocity", "acceleration", "jerk_limit", "current", "motor_torque")',
        "a voltage limit binding on its negative side reports df*/d(limit) > 0",
    ),
    Mutant(
        "active-path-df-unscaled",
        "capaman_nlp/planning/active.py",
        "df_dlimit=-(abs(lam) if group in _MAGNITUDES else lam) / scale[i],",
        "df_dlimit=-(abs(lam) if group in _MAGNITUDES else lam),",
        "df*/d(limit) of a path limit per unit of its scaled row, not of the limit",
    ),
    Mutant(
        "active-task-df-sign",
        "capaman_nlp/planning/active.py",
        "df_dlimit=-lam,",
        "df_dlimit=lam,",
        "df*/d(limit) of a binding hull, window or task time with the wrong sign",
        within="_task_active",
    ),
    Mutant(
        "active-task-side-swapped",
        "capaman_nlp/planning/active.py",
        'hi, (i, j) = ("1" if lam > 0 else "0"), divmod(idx - gs.start, max(cols, 1))',
        'hi, (i, j) = ("0" if lam > 0 else "1"), divmod(idx - gs.start, max(cols, 1))',
        "a task limit binding on its lower side is named after its upper one",
    ),
    Mutant(
        "sens-bound-side-swapped",
        "capaman_nlp/studies/sensitivities.py",
        "bound_g = np.where(lam_g > 0, dubg, dlbg)",
        "bound_g = np.where(lam_g < 0, dubg, dlbg)",
        "a constraint's multiplier paired with the derivative of its other bound",
    ),
    Mutant(
        "sens-constraint-term-sign",
        "capaman_nlp/studies/sensitivities.py",
        "d = float(dLdp @ dp - np.nansum(lam_x * bx) - np.nansum(lam_g * bg))",
        "d = float(dLdp @ dp - np.nansum(lam_x * bx) + np.nansum(lam_g * bg))",
        "the envelope theorem's term of a moving constraint bound with the wrong sign",
    ),
    Mutant(
        "sens-central-width-halved",
        "capaman_nlp/studies/sensitivities.py",
        "return plus, minus, 2 * h",
        "return plus, minus, h",
        "the central difference of the problem-to-numbers mapping divided by h, not 2h",
    ),
    # exports and sampling grids: the rate written, the rate stated
    Mutant(
        "grid-steps-rounded-down",
        "capaman_nlp/model/sampling.py",
        "steps = max(1, int(round(travel_time * rate)))",
        "steps = max(1, int(travel_time * rate))",
        "the output grid's step count rounded down: up to a whole step from the request",
    ),
    Mutant(
        "grid-states-the-request",
        "capaman_nlp/model/sampling.py",
        "return np.linspace(0.0, travel_time, steps + 1), steps / travel_time",
        "return np.linspace(0.0, travel_time, steps + 1), rate",
        "the rate reported for a grid is the one asked for, not the one written",
    ),
    Mutant(
        "grid-one-sample-short",
        "capaman_nlp/model/sampling.py",
        "return np.linspace(0.0, travel_time, steps + 1), steps / travel_time",
        "return np.linspace(0.0, travel_time, steps), steps / travel_time",
        "one sample fewer than the stated steps: the written rate is not the stated one",
    ),
    Mutant(
        "exact-end-rate-states-the-request",
        "capaman_nlp/reports/export.py",
        'return t, {"rate_hz": used, "period_s": 1.0 / used, '
        '"exact_end_rate": True, "events_s": []}',
        'return t, {"rate_hz": rate, "period_s": 1.0 / used, '
        '"exact_end_rate": True, "events_s": []}',
        "an export with --exact-end-rate states the requested rate, not the one written",
    ),
    Mutant(
        "export-skips-task-events",
        "capaman_nlp/reports/export.py",
        "grid, events = fine_grid(sol.travel_time, rate), np.array(event_times(sol))",
        "grid, events = fine_grid(sol.travel_time, rate), np.array([])",
        "a task's arrivals and dwell ends are not samples of its export",
    ),
    Mutant(
        "spline-knots-not-in-time",
        "capaman_nlp/reports/export.py",
        '"knots_s": (t0 + path.spline.knots * T).tolist(),',
        '"knots_s": (t0 + path.spline.knots).tolist(),',
        "spline.json's knots are on u in [0, 1], not in seconds",
    ),
    Mutant(
        "joint-trajectory-ns-truncated",
        "capaman_nlp/reports/export.py",
        "ns = int(round(float(tk) * 1e9))",
        "ns = int(float(tk) * 1e9)",
        "time_from_start truncated to the nanosecond below (up to 1 ns early)",
    ),
    Mutant(
        "csv-states-the-request",
        "capaman_nlp/reports/solution_files.py",
        "return used",
        "return rate",
        "trajectory.csv's rate in summary.md and export.json is the requested one",
    ),
    # output safety: the working directory and the result being read
    Mutant(
        "safety-cwd-parents-allowed",
        "capaman_nlp/reports/safety.py",
        "if path == cwd or path in cwd.parents:",
        "if path == cwd:",
        "--out .. from inside a result folder replaces the folder holding the working directory",
    ),
    Mutant(
        "safety-cwd-itself-allowed",
        "capaman_nlp/reports/safety.py",
        "if path == cwd or path in cwd.parents:",
        "if path in cwd.parents:",
        "--out . inside a result folder of the command's kind replaces the working directory",
    ),
    Mutant(
        "safety-cwd-parent-only",
        "capaman_nlp/reports/safety.py",
        "if path == cwd or path in cwd.parents:",
        "if path == cwd or path == cwd.parent:",
        "--out ../.. from two levels inside a result folder is allowed",
    ),
    Mutant(
        "safety-reading-parents-allowed",
        "capaman_nlp/reports/safety.py",
        "if path == src or path in src.parents:",
        "if path == src:",
        "an export or replay into a folder holding its source replaces the source",
    ),
    Mutant(
        "safety-reading-parent-only",
        "capaman_nlp/reports/safety.py",
        "if path == src or path in src.parents:",
        "if path == src or path == src.parent:",
        "an export into a folder holding its source two levels down replaces the source",
    ),
    Mutant(
        "safety-reading-unresolved",
        "capaman_nlp/reports/safety.py",
        "src = Path(reading).expanduser().resolve()",
        "src = Path(reading).expanduser()",
        "a relative source path is compared with a resolved target: never equal",
    ),
    Mutant(
        "output-reading-not-passed",
        "capaman_nlp/reports/output.py",
        "target = check_target(target, marker, reading=reading)",
        "target = check_target(target, marker)",
        "atomic_dir forgets the result being read: export_result may replace its own source",
    ),
    # the compiled per-node physics and its cache
    Mutant(
        "compiled-acceleration-once",
        "capaman_nlp/transcription/compiled/mapping.py",
        "ddalpha = ca.mtimes(CP, A[2]) / TT**2",
        "ddalpha = ca.mtimes(CP, A[2]) / TT",
        "the compiled map's crank accelerations scaled by 1/Tt, not 1/Tt^2",
    ),
    Mutant(
        "compiled-basis-dense",
        "capaman_nlp/transcription/compiled/mapping.py",
        "A = [ca.sparsify(ca.DM(a)) for a in A]  # structural zeros: the Jacobian keeps the "
        "support",
        "A = [ca.DM(a) for a in A]",
        "structural zeros of the basis kept: every node depends on every control point",
    ),
    Mutant(
        "compiled-power-of-acceleration",
        "capaman_nlp/transcription/compiled/codegen.py",
        "[ca.vertcat(tau * dq, tau, s, reach)],",
        "[ca.vertcat(tau * ddq, tau, s, reach)],",
        "the compiled node's power is tau alpha'' instead of tau alpha'",
    ),
    Mutant(
        "compiled-name-ignores-flags",
        "capaman_nlp/transcription/compiled/index.py",
        'parts = [code, ca.CasadiMeta.version(), " ".join(compiler.CFLAGS)]',
        "parts = [code, ca.CasadiMeta.version()]",
        "a library built with other compiler flags is found under the same name",
    ),
    # robust planning over machine scenarios (tests/test_scenarios.py)
    Mutant(
        "scenarios-verify-nominal-only",
        "capaman_nlp/planning/verify_scenarios.py",
        "for (name, m), ek in zip(problem.machines, e)",
        "for (name, m), ek in zip(problem.machines[:1], e)",
        "a robust plan is checked on the nominal machine only: the heavy one may break its limit",
    ),
    Mutant(
        "scenarios-violations-not-joined",
        "capaman_nlp/planning/verify_scenarios.py",
        "v.violated = list(dict.fromkeys(k for _, c in checks for k in c.violated))",
        "v.violated = list(v.violated)",
        "a scenario's violation is listed but the plan is still called ok",
    ),
    Mutant(
        "scenarios-torque-rows-nominal-only",
        "capaman_nlp/transcription/parameters.py",
        "dyn = (0,) + tuple(",
        "dyn = (0,) or tuple(",
        "the torque rows of the scenarios are never imposed",
    ),
    Mutant(
        "scenarios-worst-is-nominal",
        "capaman_nlp/transcription/build.py",
        "return ca.mmax(ca.vertcat(*energies))",
        "return energies[0]",
        "the worst-case energy is the nominal machine's",
    ),
    Mutant(
        "scenarios-not-machine-keys-accepted",
        "capaman_nlp/problem/scenarios.py",
        "ok = parts[0] in MACHINE_SECTIONS and (",
        "ok = True or (",
        "a scenario may change a limit or the task, which one shared plan cannot honour",
    ),
    Mutant(
        "scenarios-box-unbounded",
        "capaman_nlp/problem/scenarios.py",
        "if len(flat) > MAX_RANGE_KEYS:",
        "if False:",
        "a box of 20 ranges would build a million machines",
    ),
    Mutant(
        "scenarios-hold-nominal-only",
        "capaman_nlp/planning/prechecks.py",
        "if problem.is_robust:",
        "if False:",
        "a scenario that cannot hold its rest pose is not proven infeasible",
    ),
    Mutant(
        "scenarios-compare-unchecked",
        "capaman_nlp/studies/robustness.py",
        "if not base.is_robust:",
        "if False:",
        "compare: nominal on a problem without scenarios compares a plan with itself",
    ),
    # --- minimum time by linear programs (planning/time_optimal.py, leg_programs.py, ...)
    Mutant(
        "lp-no-final-stretch",
        "capaman_nlp/planning/time_optimal.py",
        "T *= max(1.0, *(leg.ratio(cp[i], T) for i, leg in enumerate(legs)))",
        "pass",
        "the LPs' plan is not stretched to its exact velocity maxima (left up to 1e-5 over)",
    ),
    Mutant(
        "lp-no-velocity-cuts",
        "capaman_nlp/planning/leg_programs.py",
        "if not len(over):",
        "if True:",
        "no cut at the span vertices: velocity held at the samples only",
        within="cut",
    ),
    Mutant(
        "lp-step-overshoots",
        "capaman_nlp/planning/leg_programs.py",
        "return max(Tn, T)",
        "return max(Tn, T) * 1.001",
        "the step from below passes the root of the duals' cubic",
        within="_step",
    ),
    Mutant(
        "lp-infeasible-not-proven",
        "capaman_nlp/planning/time_optimal.py",
        'return None, "infeasible", leg._step(r, T)',
        'return None, "infeasible", T',
        "too short a tmax reported infeasible without a lower bound past it",
    ),
    Mutant(
        "lp-stretch-past-tmax",
        "capaman_nlp/planning/time_optimal.py",
        "if T > tmax * (1 + 1e-12):",
        "if False:",
        "the final stretch may carry Tt past the upper time limit",
        within="plan_min_time",
    ),
    Mutant(
        "lp-stale-plan-kept",
        "capaman_nlp/planning/time_optimal.py",
        "plans = [_plan_at(leg, T, leg.fresh(T)) for leg in legs]",
        "plans = [_plan_at(leg, T, leg.last[1] if leg.last else None) for leg in legs]",
        "a leg's plan solved before another leg's cuts is kept",
    ),
    Mutant(
        "lp-fixed-rows-dropped",
        "capaman_nlp/planning/time_optimal.py",
        "T = max(T, leg.floor())",
        "T = T",
        "the floor of the rows the ends alone fix is ignored",
        within="_leg_time",
    ),
    Mutant(
        "lp-tie-counted-twice",
        "capaman_nlp/planning/time_optimal.py",
        "share = 1.0 / max(len(binding), 1)",
        "share = 1.0",
        "tied legs each report the whole derivative",
    ),
    Mutant(
        "lp-sensitivity-sign",
        "capaman_nlp/planning/leg_programs.py",
        "dT_dlimit=float(-(y[i] * T ** k[i] * inv[i]) / dg_dT),",
        "dT_dlimit=float((y[i] * T ** k[i] * inv[i]) / dg_dT),",
        "dT*/d(limit) of a binding row with the wrong sign",
    ),
    Mutant(
        "lp-violation-labelled-optimal",
        "capaman_nlp/planning/lp_solution.py",
        "status = Status.OPTIMAL if not ver.violated else Status.LIMIT_VIOLATED",
        "status = Status.OPTIMAL",
        "an LP plan that breaks a dynamic limit on the grid is labelled optimal",
    ),
]


@dataclass
class Outcome:
    """What became of one mutant."""

    mutant: Mutant
    line: int | None  # 1-based line number in the copy (None: not applicable)
    result: str  # killed, survived, not applicable
    time_s: float = 0.0
    detail: str = ""


def locate(tree: Path, m: Mutant) -> tuple[int | None, str]:
    """(index of the one line of ``m.path`` whose stripped text is ``m.original``, reason)."""
    path = tree / m.path
    if not path.is_file():
        return None, f"{m.path} does not exist"
    text = path.read_text()
    hits = [i for i, line in enumerate(text.splitlines()) if line.strip() == m.original]
    if m.within:
        spans = [
            range(node.lineno - 1, node.end_lineno or node.lineno)
            for node in ast.walk(ast.parse(text))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == m.within
        ]
        if len(spans) != 1:
            return None, f"function {m.within} found {len(spans)} times"
        hits = [i for i in hits if i in spans[0]]
    if len(hits) != 1:
        return None, f"original line found {len(hits)} times"
    return hits[0], ""


def apply(tree: Path, m: Mutant, index: int) -> str:
    """Write the mutant into ``tree``; return the file's original text (to restore)."""
    path = tree / m.path
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    old = lines[index]
    indent = old[: len(old) - len(old.lstrip())]
    ending = old[len(old.rstrip("\r\n")) :]
    lines[index] = indent + m.replacement + ending
    path.write_text("".join(lines))
    return text


def copy_repo(source: str, dest: Path, extra: list[str] | None = None) -> Path:
    """A copy of the repository in ``dest``/repo: the working tree, or HEAD plus the
    working-tree files ``extra`` (paths relative to the repository).
    """
    tree = dest / "repo"
    if source == "worktree":
        shutil.copytree(
            ROOT,
            tree,
            ignore=shutil.ignore_patterns(
                ".venv",
                ".git",
                "results",
                "build",
                "__pycache__",
                ".pytest_cache",
                ".mypy_cache",
                ".ruff_cache",
                "*.egg-info",
                "*.partial",
            ),
        )
        # results/ holds the user's runs too; the committed files are the docs' (the tests
        # read them), so only those come along
        tracked = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "results"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.split()
        for rel in tracked:
            (tree / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, tree / rel)
        return tree
    tree.mkdir()
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "HEAD"], check=True, capture_output=True
    )
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    for rel in extra or []:
        (tree / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, tree / rel)
    return tree


def forget_bytecode(tree: Path, rel: str) -> None:
    """Remove the cached byte code of one source file: a mutant and its original can have
    the same size and time stamp (to the second), and Python would then run a stale .pyc.
    """
    src = tree / rel
    for pyc in (src.parent / "__pycache__").glob(f"{src.stem}.*.pyc"):
        pyc.unlink()


def environment(tree: Path) -> dict[str, str]:
    """The process environment with the copy first on the import path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)
    env.pop("PYTEST_ADDOPTS", None)
    return env


def check_import(python: str, tree: Path, env: dict[str, str]) -> None:
    """Raise unless ``import capaman_nlp`` in the copy imports the copy."""
    r = subprocess.run(
        [python, "-c", "import capaman_nlp; print(capaman_nlp.__file__)"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    where = Path(r.stdout.strip()).resolve()
    if tree.resolve() not in where.parents:
        raise RuntimeError(f"the copy imports capaman_nlp from {where}, not from {tree}")


def run_tests(
    python: str, tree: Path, env: dict[str, str], tests: list[str], log: Path | None = None
) -> tuple[bool, float, str]:
    """(passed, wall time [s], first failure or last line) of ``pytest -x -q`` in the copy;
    pytest's whole output goes to ``log`` when given.
    """
    cmd = [python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    t = time.perf_counter()
    try:
        r = subprocess.run(
            cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        return False, time.perf_counter() - t, f"timeout after {TIMEOUT_S:.0f} s"
    wall = time.perf_counter() - t
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(r.stdout + r.stderr)
    lines = r.stdout.strip().splitlines()
    failed = [ln for ln in lines if ln.startswith(("FAILED", "ERROR"))]
    detail = failed[0] if failed else (lines[-1] if lines else r.stderr.strip()[-200:])
    return r.returncode == 0, wall, detail


def table(outcomes: list[Outcome]) -> str:
    """The report: one row per mutant, then the kill ratio."""
    rows = [("mutant", "file:line", "result", "time [s]", "first failing test / note")]
    for o in outcomes:
        where = f"{o.mutant.path.removeprefix('capaman_nlp/')}:{o.line if o.line else '?'}"
        rows.append(
            (o.mutant.name, where, o.result, f"{o.time_s:.1f}" if o.line else "-", o.detail)
        )
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    out = ["  ".join(c.ljust(w) for c, w in zip(r[:4], widths)) + "  " + r[4] for r in rows]
    applicable = [o for o in outcomes if o.result != "not applicable"]
    killed = sum(o.result == "killed" for o in applicable)
    out.append(
        f"\nkilled {killed} of {len(applicable)} applicable mutants"
        + (f" ({100.0 * killed / len(applicable):.0f} %)" if applicable else "")
        + (
            f"; {len(outcomes) - len(applicable)} not applicable"
            if len(applicable) < len(outcomes)
            else ""
        )
    )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--list", action="store_true", help="list the mutants and where they apply, run nothing"
    )
    ap.add_argument(
        "--only", action="append", metavar="NAME", help="run only this mutant (repeatable)"
    )
    ap.add_argument(
        "--tests",
        nargs="+",
        default=[],
        metavar="PATH",
        help="test paths or node ids for pytest (default: the whole default suite)",
    )
    ap.add_argument(
        "--source",
        choices=("worktree", "head"),
        default="worktree",
        help="what to copy: the working tree (default) or HEAD (see --with)",
    )
    ap.add_argument(
        "--with",
        dest="extra",
        action="append",
        default=[],
        metavar="PATH",
        help="with --source head: also copy this working-tree file (repeatable)",
    )
    ap.add_argument(
        "--python",
        default=str(PYTHON if PYTHON.exists() else sys.executable),
        help="interpreter that runs the tests (default: the project's .venv)",
    )
    ap.add_argument(
        "--keep", action="store_true", help="keep the temporary copy (its path is printed)"
    )
    ap.add_argument(
        "--logs", type=Path, metavar="DIR", help="write pytest's output of each run to DIR/NAME.txt"
    )
    args = ap.parse_args(argv)
    # A job started in the background (``cmd &``, nohup) inherits SIGINT ignored, and so
    # would every process of the suite: its Ctrl-C test (test_signals) would then wait
    # for a solve that ignores the signal. Restored here, exec gives the tests the default.
    signal.signal(signal.SIGINT, signal.default_int_handler)

    known = {m.name for m in MUTANTS}
    unknown = [n for n in args.only or [] if n not in known]
    if unknown:
        ap.error(f"unknown mutant(s) {unknown}; known: {', '.join(sorted(known))}")
    mutants = [m for m in MUTANTS if not args.only or m.name in args.only]
    missing = [p for p in args.extra if not (ROOT / p).is_file()]
    if missing or (args.extra and args.source != "head"):
        ap.error(f"--with needs --source head and existing files (not found: {missing})")

    if args.list:
        for m in mutants:
            index, why = locate(ROOT, m)
            where = (
                f"{m.path}:{index + 1}"
                if index is not None
                else f"{m.path}: not applicable ({why})"
            )
            print(f"{m.name:30s} {where}\n{'':30s} {m.why}")
        return 0

    tmp = Path(tempfile.mkdtemp(prefix="capaman-mutation-"))
    try:
        tree = copy_repo(args.source, tmp, args.extra)
        env = environment(tree)
        check_import(args.python, tree, env)
        print(
            f"copy: {tree} ({args.source}); tests: {' '.join(args.tests) or 'default suite'}",
            flush=True,
        )
        logs = args.logs.resolve() if args.logs else None
        ok, wall, detail = run_tests(
            args.python, tree, env, args.tests, logs / "unmutated.txt" if logs else None
        )
        print(f"unmutated: {'passed' if ok else 'FAILED'} in {wall:.1f} s ({detail})", flush=True)
        if not ok:
            print("the suite must pass on the unmutated copy first", file=sys.stderr)
            return 2
        outcomes = []
        for m in mutants:
            index, why = locate(tree, m)
            if index is None:
                outcomes.append(Outcome(m, None, "not applicable", detail=why))
                print(f"{m.name}: not applicable ({why})", flush=True)
                continue
            original = apply(tree, m, index)
            forget_bytecode(tree, m.path)
            try:
                passed, wall, detail = run_tests(
                    args.python, tree, env, args.tests, logs / f"{m.name}.txt" if logs else None
                )
            finally:
                (tree / m.path).write_text(original)
                forget_bytecode(tree, m.path)
            outcome = Outcome(
                m, index + 1, "survived" if passed else "killed", wall, "" if passed else detail
            )
            outcomes.append(outcome)
            print(f"{m.name}: {outcome.result} in {wall:.1f} s {outcome.detail}", flush=True)
        print()
        print(table(outcomes))
        return 1 if any(o.result == "survived" for o in outcomes) else 0
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
