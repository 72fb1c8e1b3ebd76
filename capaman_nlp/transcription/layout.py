"""Named blocks of a flat vector: the decision vector, the parameters, the constraints."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Layout:
    """Offsets of named blocks in a flat vector: name -> (start, shape)."""

    entries: dict[str, tuple[int, tuple[int, int]]]

    @classmethod
    def of(cls, shapes: dict[str, tuple[int, int]]) -> Layout:
        """Blocks laid out one after another in the order given."""
        entries, k = {}, 0
        for name, shape in shapes.items():
            entries[name] = (k, shape)
            k += shape[0] * shape[1]
        return cls(entries)

    @property
    def size(self) -> int:
        """Length of the flat vector."""
        start, shape = list(self.entries.values())[-1]
        return start + shape[0] * shape[1]

    def slice(self, name: str) -> slice:
        """Slice of block ``name`` in the flat vector."""
        start, shape = self.entries[name]
        return slice(start, start + shape[0] * shape[1])

    def get(self, v: Any, name: str) -> Any:
        """Block ``name`` of ``v`` (numpy or CasADi), reshaped row-major to its shape."""
        start, shape = self.entries[name]
        blk = v[start : start + shape[0] * shape[1]]
        if isinstance(blk, np.ndarray):
            return blk.reshape(shape)
        return ca.reshape(blk, shape[1], shape[0]).T  # row-major, like numpy
