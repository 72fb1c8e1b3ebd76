"""The machine as numbers: the model parameter vector every graph of the model takes.

Geometry and mass data enter the CasADi graphs as one parameter vector (order
``PARAM_NAMES``, SI units), so one graph serves every machine and parametric
sensitivities come for free. Anything with a ``model_parameters`` attribute (a
:class:`~capaman_nlp.problem.Problem`) or the vector itself can be passed where a
*machine* is expected; this layer never needs to know what a problem is.
"""

from __future__ import annotations

from typing import Any, Protocol, Union, runtime_checkable

import numpy as np

#: Order of the model parameter vector (SI units): link lengths a, b, h [m], radii r_p,
#: r_b [m], platform mass M (payload included) and leg masses m_b, m_c, m_h [kg], the
#: platform's principal inertia Ixx, Iyy, Izz [kg m^2] and gravity g [m/s^2].
PARAM_NAMES = ("a", "b", "h", "r_p", "r_b", "M", "m_b", "m_c", "m_h", "Ixx", "Iyy", "Izz", "g")
N_PARAM = len(PARAM_NAMES)


@runtime_checkable
class HasParameters(Protocol):
    """Something that knows its (13,) model parameter vector."""

    @property
    def model_parameters(self) -> np.ndarray:
        """(13,) parameters in the order of ``PARAM_NAMES``."""


Machine = Union[HasParameters, np.ndarray, "list[float]"]


def parameters_of(machine: Any) -> np.ndarray:
    """(13,) model parameters of ``machine`` (an object with ``model_parameters`` or a vector)."""
    p = getattr(machine, "model_parameters", machine)
    arr = np.asarray(p, dtype=float).ravel()
    if arr.shape != (N_PARAM,):
        raise ValueError(
            f"a machine needs {N_PARAM} parameters {PARAM_NAMES}, got shape {arr.shape}"
        )
    return arr


def unpack(p: Any) -> dict[str, Any]:
    """Name the entries of a parameter vector (numeric or symbolic)."""
    return {name: p[i] for i, name in enumerate(PARAM_NAMES)}


def plate_inertia(mass: float, radius: float) -> tuple[float, float, float]:
    """Principal inertia [kg m^2] of a thin uniform equilateral plate of circumradius
    ``radius`` [m]: M r^2 (1/8, 1/8, 1/4) (the default platform, docs/model.md).
    """
    return (mass * radius * radius / 8, mass * radius * radius / 8, mass * radius * radius / 4)
