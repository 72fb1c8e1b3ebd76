"""A YAML reader that a hostile file cannot exhaust: size, values, aliases, depth, duplicates.

``yaml.safe_load`` already refuses arbitrary objects, but not a 2 KB "billion laughs"
alias bomb (9 x 9 aliases took 80 s and 6.8 GB), nesting deep enough to overflow the
stack, a device such as ``/dev/zero`` that never ends, a long flow list (1 MiB of
``[1,1,...]`` took 34-77 s and 394 MB: PyYAML's parser costs ~40 us a value in Python),
or a key given twice (where the last silently wins: a second ``limits:`` block dropped a
torque limit, and ``{torque: [-0.6, 0.6], torque: [-100, 100]}`` on one line did too).
:func:`read_yaml` refuses each with one :class:`~capaman_nlp.exceptions.ProblemError`:

* a file larger than ``MAX_BYTES`` (256 KiB; the problem and study files are 0.3-3.4 KB),
* more than ``MAX_VALUES`` values (20 000 scalars, lists and mappings, each alias
  counted as the values it stands for; the files hold 13-109). The count stops the
  parser there, so no file costs more than ~0.3 s (libyaml's parser) or ~1 s (PyYAML's
  own) and ~25 MB to refuse, and 32 aliases cannot make a 40 KB file stand for 10^9
  values (what a message quoting such a value would have walked),
* more than ``MAX_ALIASES`` aliases (32), an alias inside the node it names (a
  recursive structure), or nesting deeper than ``MAX_DEPTH`` (24) levels,
* a key given twice in one mapping, block or flow style alike: the message names the
  dotted key and the line and column of both. Keys are compared as the values they
  read as (``1``, ``0x1`` and ``true`` are one key, as in the dict they would build).

Merge keys (``<<: *base``) work as YAML 1.1 says: a key written in the mapping overrides
the one merged in (that is not a duplicate); ``<<`` itself given twice is.

The checks are composer hooks in Python, so ``yaml.CSafeLoader`` (whose composer is C)
cannot be used; libyaml's *parser* (``yaml._yaml.CParser``) feeds the same Python
composer where PyYAML was built with it (a 256 KiB flow list is refused in 0.3 s instead
of 1.0 s), else PyYAML's own parser does. Both read ``1e-6`` and ``-5e0`` as numbers
(YAML 1.1 wants a dot in a float; people do not).
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.resolver import Resolver

from ..exceptions import ProblemError

try:
    from yaml._yaml import CParser

    HAVE_LIBYAML = True
except ImportError:  # PyYAML built without libyaml
    HAVE_LIBYAML = False

MAX_BYTES = 256 * 1024  # a problem or study file is a few KB
MAX_VALUES = 20_000  # scalars, lists and mappings, aliases expanded; the files hold <= 109
MAX_ALIASES = 32
MAX_DEPTH = 24

_MERGE = "tag:yaml.org,2002:merge"
_VALUE = "tag:yaml.org,2002:value"
_EXP_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


def _where(node: Node) -> str:
    mark = node.start_mark
    return f"line {mark.line + 1} column {mark.column + 1}"


class _Checks:
    """Composer hooks (mixed in before :class:`~yaml.composer.Composer`): limits on values,
    aliases and depth, and no key twice in a mapping; dotted keys kept for the messages.
    """

    def _start_checks(self, source: str) -> None:
        self._source, self._aliases, self._depth, self._values = source, 0, 0, 0
        self._keys: list[str] = []
        self._sizes: dict[
            int, int
        ] = {}  # id -> values, aliases expanded, of each finished collection

    def _count(self, values: int) -> None:
        self._values += values
        if self._values > MAX_VALUES:
            raise ProblemError(
                "<file>",
                self._source,
                f"holds more than {MAX_VALUES} YAML values, aliases "
                "expanded (a problem or study file needs a few hundred)",
            )

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        alias = self.check_event(yaml.AliasEvent)  # type: ignore[attr-defined]
        if alias:
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise ProblemError(
                    "<file>", self._source, f"uses more than {MAX_ALIASES} YAML aliases"
                )
        else:
            self._count(1)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise ProblemError("<file>", self._source, f"nests deeper than {MAX_DEPTH} levels")
        if index is not None:
            self._keys.append(
                str(index.value)
                if isinstance(index, ScalarNode)
                else str(index)
                if isinstance(index, int)
                else "?"
            )
        before = self._values
        try:
            node = super().compose_node(parent, index)  # type: ignore[misc]
            collection = isinstance(node, (MappingNode, SequenceNode))
            if alias and collection and id(node) not in self._sizes:
                raise ProblemError(
                    ".".join(self._keys) or "<file>",
                    self._source,
                    f"is an alias inside the node it names ({_where(node)}): a recursive structure",
                )
        finally:
            self._depth -= 1
            if index is not None:
                self._keys.pop()
        if alias:
            self._count(self._sizes.get(id(node), 1))
        elif collection:
            self._sizes[id(node)] = self._values - before + 1
        return node

    def compose_mapping_node(self, anchor: Any) -> MappingNode:
        node: MappingNode = super().compose_mapping_node(anchor)  # type: ignore[misc]
        seen: dict[Any, Node] = {}
        for key_node, _ in node.value:
            key = self._key_of(key_node)
            if key is None:
                continue
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # unhashable: the constructor says so
                continue
            if first is not key_node:
                name = "<<" if key_node.tag == _MERGE else str(key)
                raise ProblemError(
                    ".".join([*self._keys, name]),
                    self._source,
                    f"is given twice: at {_where(first)} and at {_where(key_node)}",
                )
        return node

    def _key_of(self, node: Node) -> Any:
        """What a key reads as (None for a list or mapping as a key: never a duplicate here)."""
        if not isinstance(node, ScalarNode):
            return None
        if node.tag == _MERGE:
            return (_MERGE,)  # equal to no value a file can hold
        if node.tag == _VALUE:
            return "="  # what the constructor turns it into
        return self.construct_object(node, deep=True)  # type: ignore[attr-defined]


class _PyLoader(_Checks, yaml.SafeLoader):
    """SafeLoader (PyYAML's parser in Python) with the checks of :class:`_Checks`."""

    def __init__(self, stream: str, source: str) -> None:
        super().__init__(stream)
        self._start_checks(source)


_PyLoader.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789"))
_Loader: Any = _PyLoader

if HAVE_LIBYAML:

    class _CLoader(_Checks, Composer, CParser, SafeConstructor, Resolver):
        """libyaml's parser (events in C) under the same Python composer and checks."""

        def __init__(self, stream: str, source: str) -> None:
            CParser.__init__(self, stream)
            Composer.__init__(self)
            SafeConstructor.__init__(self)
            Resolver.__init__(self)
            self._start_checks(source)

    _CLoader.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789"))
    _Loader = _CLoader


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file within the limits above (``key = "<file>"`` in every error but a
    duplicate key's or a recursive alias's, which name the dotted key).
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ProblemError("<file>", str(p), f"cannot be read ({exc.__class__.__name__})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ProblemError("<file>", str(p), "is not a regular file")
    too_big = f"input files are at most {MAX_BYTES} bytes ({MAX_BYTES // 1024} KiB)"
    if st.st_size > MAX_BYTES:
        raise ProblemError("<file>", str(p), f"is {st.st_size} bytes; {too_big}")
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError("<file>", str(p), f"cannot be read ({exc.__class__.__name__})") from None
    if len(raw) > MAX_BYTES:  # it grew after the stat
        raise ProblemError("<file>", str(p), f"holds more than {MAX_BYTES} bytes; {too_big}")
    reader = _Loader(text, str(p))
    try:
        return reader.get_single_data()
    except yaml.YAMLError as exc:
        if "nesting depth" in str(getattr(exc, "problem", "")):  # libyaml's own limit (1000 levels)
            raise ProblemError("<file>", str(p), f"nests deeper than {MAX_DEPTH} levels") from None
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ProblemError("<file>", str(p), f"is not valid YAML{where}") from None
    except RecursionError:
        raise ProblemError("<file>", str(p), f"nests deeper than {MAX_DEPTH} levels") from None
    except ProblemError:  # the loader's own refusals (a ValueError too)
        raise
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ProblemError(
            "<file>", str(p), f"holds a value Python cannot read ({str(exc)[:80]})"
        ) from None
    finally:
        reader.dispose()
