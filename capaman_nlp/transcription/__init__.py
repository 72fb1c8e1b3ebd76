"""The transcription layer: the planning problem as a symbolic CasADi NLP (build only).

The modules, one concept each: named vector blocks (:mod:`.layout`), the per-node graphs
(:mod:`.nodes`) and their compiled C (:mod:`.compiled`), the motors' terms (:mod:`.motors`),
a task's segments in x (:mod:`.segments`), problem -> parameters and bounds
(:mod:`.parameters`), per-leg row scales (:mod:`.scaling`), pinned free lifts
(:mod:`.lift_pins`), the per-machine graph of a plan (:mod:`.graphs`), the NLP
(:mod:`.nlp`), its build (:mod:`.build`) and the kinematic NLP (:mod:`.kinematic`);
docs/architecture.md.
"""

from .build import build_nlp
from .layout import Layout
from .nlp import NLP
from .parameters import (
    ENERGY_COEFFS,
    MOTOR_GROUPS,
    bounds,
    check_compatible,
    machine_sets,
    parameter_layout,
    parameter_values,
)

__all__ = [
    "Layout",
    "NLP",
    "build_nlp",
    "ENERGY_COEFFS",
    "MOTOR_GROUPS",
    "bounds",
    "check_compatible",
    "machine_sets",
    "parameter_layout",
    "parameter_values",
]
