"""Machine scenarios of a robust problem (the ``scenarios`` section).

One trajectory is planned for several machines at once: the nominal problem and
scenarios that change some of its *machine* keys (masses, payload, platform inertia,
geometry, gravity, motor parameters). Two forms are read, with keys dotted
(``masses.payload: 1.0``) or nested (``masses: {payload: 1.0}``)::

    scenarios:                       # a list: each entry overrides machine keys
      - {name: empty, masses.payload: 0.0}
      - {name: heavy, masses.payload: 1.0, masses.platform: 3.1}

    scenarios:
      ranges: {masses.payload: [0.0, 1.0], geometry.h: [0.114, 0.118]}

A box of k ranges gives its 2^k corners (k at most :data:`MAX_RANGE_KEYS`); the nominal
machine is always scenario 0, named ``nominal``. Every scenario is validated as a whole
problem (the nominal one with its changes), so an unreachable pose or a negative mass in
any scenario is an error naming the scenario's key. A scenario keeps the nominal task in
crank angles: the robot is commanded crank angles, and on a machine of other link
lengths the same angles put the platform elsewhere.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..exceptions import ProblemError
from .checks import file_name, interval, set_dotted

#: The machine keys a scenario may change (dotted, the first parts). Limits, the task,
#: the objective and the motors' ratings (``actuators.limits``), regeneration and
#: smoothing are the same for every scenario: they are the plan's, not the machine's.
MACHINE_SECTIONS = ("geometry", "masses", "platform_inertia", "gravity", "actuators")
ACTUATOR_KEYS = (
    "gear_ratio",
    "torque_constant",
    "resistance",
    "rotor_inertia",
    "viscous",
    "coulomb",
)
#: A box of more ranges than this (2^k corners) is refused: give a list instead.
MAX_RANGE_KEYS = 4
#: Scenarios of a list, at most (each adds its path constraints to the NLP).
MAX_SCENARIOS = 32
NOMINAL = "nominal"


@dataclass(frozen=True)
class Scenario:
    """One machine: its ``name`` and the machine keys it changes (dotted key -> value)."""

    name: str
    changes: tuple[tuple[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """As in a problem file, nested (``{name, masses: {payload: 1.0}}``)."""
        out: dict[str, Any] = {"name": self.name}
        for key, value in self.changes:
            _nest(out, key, value)
        return out


@dataclass(frozen=True)
class Scenarios:
    """The scenarios of a problem: ``entries`` without the nominal, ``ranges`` when given
    as a box (dotted key -> (lo, hi)), else None.
    """

    entries: tuple[Scenario, ...]
    ranges: tuple[tuple[str, tuple[float, float]], ...] | None = None

    def to_dict(self) -> Any:
        """As in a problem file (nested keys), a list or ``{ranges: ...}``."""
        if self.ranges is None:
            return [s.to_dict() for s in self.entries]
        box: dict[str, Any] = {}
        for key, (lo, hi) in self.ranges:
            _nest(box, key, [lo, hi])
        return {"ranges": box}


def _nest(d: dict[str, Any], dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def flatten(key: str, data: Mapping[str, Any]) -> dict[str, Any]:
    """Nested mappings as dotted keys: ``{masses: {payload: 1}}`` -> ``{masses.payload: 1}``."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if not isinstance(k, str):
            raise ProblemError(f"{key}.{k}" if key else str(k), v, "keys must be strings")
        if isinstance(v, Mapping):
            out.update({f"{k}.{kk}": vv for kk, vv in flatten(f"{key}.{k}", v).items()})
        else:
            out[k] = v
    return out


def check_machine_key(key: str, dotted: str, value: Any) -> None:
    """Raise unless ``dotted`` names a machine key a scenario may change
    (:data:`MACHINE_SECTIONS`).
    """
    parts = dotted.split(".")
    ok = parts[0] in MACHINE_SECTIONS and (
        len(parts) > 1 or parts[0] in ("gravity", "platform_inertia")
    )
    if parts[0] == "actuators":
        ok = len(parts) in (2, 3) and parts[1] in ACTUATOR_KEYS
    if not ok:
        raise ProblemError(
            key,
            value,
            "is not a machine key a scenario may change: use geometry.*, masses.*, "
            f"platform_inertia, gravity or actuators.{{{', '.join(ACTUATOR_KEYS)}}} "
            "(limits, the task and the objective are the same in every scenario)",
        )


def _entry(i: int, data: Any, seen: set[str]) -> Scenario:
    key = f"scenarios.{i}"
    if not isinstance(data, Mapping):
        raise ProblemError(key, data, "must be a mapping {name: ..., <machine key>: value, ...}")
    if "name" not in data:
        raise ProblemError(f"{key}.name", None, "missing required key")
    name = file_name(f"{key}.name", data["name"])
    if name == NOMINAL or name in seen:
        raise ProblemError(
            f"{key}.name",
            name,
            "is the nominal machine's name" if name == NOMINAL else "names another scenario too",
        )
    seen.add(name)
    changes = flatten(key, {k: v for k, v in data.items() if k != "name"})
    for dotted, value in changes.items():
        check_machine_key(f"{key}.{dotted}", dotted, value)
    return Scenario(name, tuple(changes.items()))


def _corner_name(keys: list[str], values: tuple[float, ...]) -> str:
    return ",".join(f"{k.rsplit('.', 1)[-1]}={v:g}" for k, v in zip(keys, values))


def _box(data: Any) -> Scenarios:
    key = "scenarios.ranges"
    if not isinstance(data, Mapping) or not data:
        raise ProblemError(
            key, data, "must map machine keys to [lo, hi], e.g. {masses.payload: [0.0, 1.0]}"
        )
    flat: dict[str, Any] = {}
    for k, v in data.items():  # a nested mapping stops at the [lo, hi] lists
        flat.update(flatten(key, {k: v}) if isinstance(v, Mapping) else {k: v})
    if len(flat) > MAX_RANGE_KEYS:
        raise ProblemError(
            key,
            sorted(flat),
            f"{len(flat)} ranges make {2 ** len(flat)} corners; at most "
            f"{MAX_RANGE_KEYS} ranges: give the machines you need as a list (scenarios: "
            "[{name: ..., <machine key>: value}, ...])",
        )
    ranges = []
    for dotted, v in flat.items():
        check_machine_key(f"{key}.{dotted}", dotted, v)
        lo, hi = interval(f"{key}.{dotted}", v)
        ranges.append((dotted, (lo, hi)))
    names = [k for k, _ in ranges]
    corners = [
        Scenario(_corner_name(names, c), tuple(zip(names, c)))
        for c in itertools.product(*[r for _, r in ranges])
    ]
    return Scenarios(tuple(corners), tuple(ranges))


def scenarios_from_data(data: Any) -> Scenarios:
    """The ``scenarios`` section (a list, or ``{ranges: {...}}``) as :class:`Scenarios`."""
    if isinstance(data, Scenarios):
        return data
    if isinstance(data, Mapping):
        if set(data) != {"ranges"}:
            raise ProblemError(
                "scenarios",
                data,
                "must be a list of scenarios or {ranges: {<machine key>: [lo, hi]}}",
            )
        return _box(data["ranges"])
    if not isinstance(data, list) or not data:
        raise ProblemError(
            "scenarios", data, "must be a non-empty list of scenarios or {ranges: {...}}"
        )
    if len(data) > MAX_SCENARIOS:
        raise ProblemError("scenarios", f"<{len(data)} scenarios>", f"at most {MAX_SCENARIOS}")
    seen: set[str] = set()
    return Scenarios(tuple(_entry(i, d, seen) for i, d in enumerate(data)))


def scenario_key(scenarios: Scenarios, index: int, dotted: str) -> str:
    """The problem-file key of change ``dotted`` of entry ``index`` (for messages)."""
    if scenarios.ranges is not None:
        return f"scenarios.ranges.{dotted}"
    return f"scenarios.{index}.{dotted}"


def crank_space(d: dict[str, Any], alphas_deg: list[list[float]]) -> None:
    """Rewrite the task of problem data ``d`` in crank angles: ``alphas_deg`` are the resolved
    points of the nominal task (start, waypoints, end) [deg]. A scenario shares the nominal
    crank trajectory, so its platform-space targets are not solved again on its geometry.
    """
    t = d["trajectory"]
    for end, alpha in (("start", alphas_deg[0]), ("end", alphas_deg[-1])):
        if t.pop(f"{end}_m", None) is not None or f"{end}_deg" in t:
            t[f"{end}_deg"] = alpha
    if t.get("cycle"):
        t.pop("end_deg", None)
    for w, alpha in zip(t.get("waypoints", []), alphas_deg[1:]):
        if w.pop("platform_m", None) is not None:
            w["alpha_deg"] = alpha


def machine_problems(
    scenarios: Scenarios,
    base: dict[str, Any],
    build: Callable[[dict[str, Any]], Any],
    default_inertia: bool,
) -> tuple[tuple[str, Any], ...]:
    """(name, problem) of every scenario but the nominal: ``base`` (the nominal problem's data,
    without scenarios, task in crank space) with the scenario's changes, built by ``build``.
    The default platform inertia (a plate) follows a changed platform mass or radius unless
    the scenario sets the inertia itself.
    """
    out = []
    for i, sc in enumerate(scenarios.entries):
        d = copy.deepcopy(base)
        if default_inertia and not any(
            k.split(".")[0] == "platform_inertia" for k, _ in sc.changes
        ):
            d.pop("platform_inertia", None)
        for dotted, value in sc.changes:
            set_dotted(d, dotted, value)
        try:
            out.append((sc.name, build(d)))
        except ProblemError as exc:
            changed = dict(sc.changes)
            key = (
                scenario_key(scenarios, i, exc.key)
                if exc.key in changed
                else ("scenarios.ranges" if scenarios.ranges is not None else f"scenarios.{i}")
            )
            raise ProblemError(
                key, exc.value, f"in scenario {sc.name!r}: {exc.key}: {exc.reason}"
            ) from None
    return tuple(out)
