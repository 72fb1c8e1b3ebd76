"""The transcription layer: the planning problem as a symbolic CasADi NLP (build only)."""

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
