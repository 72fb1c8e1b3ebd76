"""A YAML reader that a hostile file cannot exhaust: size, aliases, depth, duplicates.

``yaml.safe_load`` already refuses arbitrary objects, but not a 2 KB "billion laughs"
alias bomb (9 x 9 aliases took 80 s and 6.8 GB), nesting deep enough to overflow the
stack, a device such as ``/dev/zero`` that never ends, or a key given twice (where the
last silently wins: a second ``limits:`` block dropped a torque limit). :func:`read_yaml`
refuses each with one :class:`~capaman_nlp.exceptions.ProblemError`. It also reads
``1e-6`` and ``-5e0`` as numbers (YAML 1.1 wants a dot in a float; people do not).
"""
from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node

from ..exceptions import ProblemError

MAX_BYTES = 1 << 20        # a problem or study file is a few KB
MAX_ALIASES = 32
MAX_DEPTH = 24

_EXP_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


class _Loader(yaml.SafeLoader):
    """SafeLoader with limits on aliases and depth, and no duplicate keys."""

    def __init__(self, stream: str, source: str) -> None:
        super().__init__(stream)
        self._source, self._aliases, self._depth = source, 0, 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise ProblemError("<file>", self._source, f"uses more than {MAX_ALIASES} YAML aliases")
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise ProblemError("<file>", self._source, f"nests deeper than {MAX_DEPTH} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                first = seen.setdefault(key, line)
            except TypeError:                  # an unhashable key: let PyYAML say so
                continue
            if first != line:
                raise ProblemError(str(key), self._source, f"is given twice (lines {first} and {line})")
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789"))


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file within the limits above (``key = "<file>"`` in every error)."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ProblemError("<file>", str(p), f"cannot be read ({exc.__class__.__name__})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ProblemError("<file>", str(p), "is not a regular file")
    if st.st_size > MAX_BYTES:
        raise ProblemError("<file>", str(p), f"is {st.st_size} bytes; at most {MAX_BYTES} are read")
    try:
        with open(p, "rb") as fh:
            text = fh.read(MAX_BYTES + 1).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError("<file>", str(p), f"cannot be read ({exc.__class__.__name__})") from None
    if len(text) > MAX_BYTES:
        raise ProblemError("<file>", str(p), f"holds more than {MAX_BYTES} bytes")
    loader = _Loader(text, str(p))
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ProblemError("<file>", str(p), f"is not valid YAML{where}") from None
    except RecursionError:
        raise ProblemError("<file>", str(p), f"nests deeper than {MAX_DEPTH} levels") from None
    except ProblemError:                  # the loader's own refusals (a ValueError too)
        raise
    except ValueError as exc:             # e.g. an integer of more than 4300 digits
        raise ProblemError("<file>", str(p), f"holds a value Python cannot read ({str(exc)[:80]})") from None
    finally:
        loader.dispose()
