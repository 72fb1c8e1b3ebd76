"""Model error for an execution: the simulated mechanism built from a perturbed problem.

``--perturb KEY=VALUE`` (or ``perturb={KEY: VALUE}`` in Python) changes one dotted key of
the problem's machine (docs/execution.md#model-error), while the plan and the controller's
feedforward stay the nominal ones. VALUE is one of

=================  ======================================================  =========================
form               meaning                                                 example
=================  ======================================================  =========================
``X``              the new value, in the key's unit                        ``masses.payload=0.5``
``X%``             X percent of the nominal value                          ``masses.bar=90%``
``+X`` / ``-X``    an absolute offset from the nominal value, in its unit  ``geometry.h=+0.002``
``+X%`` / ``-X%``  a relative offset: nominal (1 +- X/100)                 ``masses.platform=+10%``
``[...]``          a list, set as given (YAML flow syntax)                 ``limits.torque=[-1, 1]``
=================  ======================================================  =========================

A leading sign therefore always means an offset; a negative value is set through its
list (``geometry.stroke=[-0.04, 0.04]``). Offsets apply to every number of a list value
(``actuators.coulomb=+50%`` on each leg). The perturbed problem is validated as a problem
file is (exit 2 naming the key).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..exceptions import ProblemError
from ..problem import Problem

#: Keys of the machine: the simulated mechanism (bodies, motors) and its torque limits.
MACHINE_KEYS = ("geometry", "masses", "platform_inertia", "gravity", "actuators", "limits.torque")
_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_FORM = re.compile(rf"^(?P<sign>[+-])?(?P<num>{_NUMBER})(?P<pct>%)?$")


@dataclass(frozen=True)
class Change:
    """One perturbed key: what was given, the nominal value and the value simulated."""

    key: str
    given: Any
    nominal: Any
    value: Any

    def to_dict(self) -> dict[str, Any]:
        """Plain data (``replay.json``'s ``perturbed``)."""
        return {"given": self.given, "nominal": self.nominal, "value": self.value}


def parse_items(items: Sequence[str]) -> dict[str, str]:
    """``["KEY=VALUE", ...]`` (the repeated ``--perturb``) as {KEY: VALUE}.

    Raises:
        ProblemError: naming ``--perturb`` for an item without ``=``, or the key given twice.
    """
    out: dict[str, str] = {}
    for item in items:
        key, eq, value = str(item).partition("=")
        key = key.strip()
        if not eq or not key:
            raise ProblemError(
                "--perturb",
                item,
                "must be KEY=VALUE, e.g. masses.payload=0.5 or masses.platform=+10%",
            )
        if key in out:
            raise ProblemError(f"--perturb {key}", value, "given twice")
        out[key] = value.strip()
    return out


def _get(data: Any, key: str, given: Any) -> Any:
    node = data
    for part in key.split("."):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise ProblemError(f"--perturb {key}", given, "no such problem key")
    return node


def _map(nominal: Any, f: Any, key: str, given: Any) -> Any:
    """``f`` applied to every number of ``nominal`` (a number or nested lists)."""
    if isinstance(nominal, (list, tuple)):
        return [_map(v, f, key, given) for v in nominal]
    if isinstance(nominal, bool) or not isinstance(nominal, (int, float)):
        raise ProblemError(
            f"--perturb {key}",
            given,
            f"an offset or a percentage needs a number; the nominal value is {nominal!r}",
        )
    if not math.isfinite(nominal):
        raise ProblemError(
            f"--perturb {key}", given, f"the nominal value {nominal!r} is open: set it instead"
        )
    return f(float(nominal))


def _value(key: str, given: Any, nominal: Any) -> Any:
    """The simulated value of ``key`` for the ``given`` form (module doc)."""
    if not isinstance(given, str):
        if isinstance(given, float) and not math.isfinite(given):
            raise ProblemError(f"--perturb {key}", given, "must be finite")
        return list(given) if isinstance(given, tuple) else given
    text = given.strip()
    if text.startswith("["):
        import yaml

        try:
            return yaml.safe_load(text)
        except yaml.YAMLError:
            raise ProblemError(
                f"--perturb {key}", given, "is not a valid list, e.g. [-1, 1]"
            ) from None
    m = _FORM.match(text)
    if m is None:
        if isinstance(nominal, str) and re.fullmatch(r"[A-Za-z_]+", text):
            return text  # a word for a word (actuators.regeneration=none)
        raise ProblemError(
            f"--perturb {key}",
            given,
            "must be X, X%, +X, -X, +X% or -X% (a number, a percentage "
            "of the nominal value, an offset, a relative offset) or a list [..]",
        )
    x = float(m["num"])
    if m["sign"] is None:
        return _map(nominal, lambda v: v * x / 100.0, key, given) if m["pct"] else x
    s = 1.0 if m["sign"] == "+" else -1.0
    if m["pct"]:
        if not any(v != 0 for v in _flat(nominal)):
            raise ProblemError(
                f"--perturb {key}",
                given,
                "a relative change of a zero value changes nothing: "
                "give the value or an absolute offset",
            )
        return _map(nominal, lambda v: v * (1.0 + s * x / 100.0), key, given)
    return _map(nominal, lambda v: v + s * x, key, given)


def _flat(x: Any) -> list[Any]:
    if isinstance(x, (list, tuple)):
        return [v for item in x for v in _flat(item)]
    return [x]


def _check_key(key: str, given: Any) -> None:
    if not any(key == k or key.startswith(k + ".") for k in MACHINE_KEYS):
        raise ProblemError(
            f"--perturb {key}",
            given,
            "not a key of the machine: --perturb changes the simulated "
            f"mechanism ({', '.join(MACHINE_KEYS)}), not the plan",
        )


def perturbed(
    problem: Problem, perturb: Mapping[str, Any] | Sequence[str] | None
) -> tuple[Problem, list[Change]]:
    """The mechanism's problem: ``problem`` with the perturbed keys set (module doc).

    Args:
        perturb: {dotted key: value or form string}, or ``["KEY=VALUE", ...]``.

    Returns:
        (the perturbed problem, one :class:`Change` per key given, then one per other key
        that changed with them, e.g. the default plate inertia that follows ``masses.platform``,
        with ``given`` None).

    Raises:
        ProblemError: naming ``--perturb KEY`` for a key that is not the machine's or does
            not exist, or a value that is malformed or makes the problem invalid.
    """
    if not perturb:
        return problem, []
    items = parse_items(perturb) if not isinstance(perturb, Mapping) else dict(perturb)
    data = problem.to_dict()
    changes, new = [], {}
    for key, given in items.items():
        _check_key(key, given)
        nominal = _get(data, key, given)
        new[key] = _value(key, given, nominal)
        changes.append(Change(key, given, nominal, new[key]))
    try:
        out = problem.replace(new)
    except ProblemError as exc:
        name = exc.key if exc.key.startswith("--perturb") else f"--perturb {exc.key}"
        raise ProblemError(name, exc.value, exc.reason) from None
    before, after = _leaves(data), _leaves(out.to_dict())
    for k in sorted(set(before) | set(after)):
        if before.get(k) != after.get(k) and not any(
            k == c.key or k.startswith(c.key + ".") for c in changes
        ):
            changes.append(Change(k, None, before.get(k), after.get(k)))
    return out, changes


def _leaves(data: Any, prefix: str = "") -> dict[str, Any]:
    """{dotted key: leaf value} of plain problem data."""
    if isinstance(data, dict):
        return {
            k: v for key, item in data.items() for k, v in _leaves(item, f"{prefix}{key}.").items()
        }
    if isinstance(data, (list, tuple)):
        return {
            k: v for i, item in enumerate(data) for k, v in _leaves(item, f"{prefix}{i}.").items()
        }
    return {prefix[:-1]: data}
