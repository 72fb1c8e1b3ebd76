"""Old module paths (flat layout, release 0.1) that keep working for one release.

``import capaman_nlp.kinematics`` (or ``from capaman_nlp.solver import Planner``) still
works, with a :class:`DeprecationWarning` naming the new module. A meta-path finder
creates each old module on first import; its attributes are looked up, in order, in the
new modules that took over its names.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from collections.abc import Sequence
from typing import Any

PACKAGE = "capaman_nlp"

#: old module -> the new modules that hold its public names (first match wins).
MOVED: dict[str, tuple[str, ...]] = {
    "bspline": ("model.bspline",),
    "kinematics": ("model.kinematics", "model.machine", "problem.poses"),
    "dynamics": ("model.dynamics",),
    "nodes": ("transcription.nodes",),
    "nlp": ("transcription.nlp", "transcription.build", "transcription.numbers", "transcription.layout"),
    "solver": ("planning.ipopt", "records", "planning.active"),
    "verify": ("planning.verify", "model.sampling", "records"),
    "ga": ("planning.ga",),
    "seeding": ("planning.seeding",),
    "plan": ("planning.strategies", "planning.options"),
    "sensitivities": ("studies.sensitivities", "reports.sensitivity_files", "records", "units"),
    "study_results": ("reports.study_files",),
    "results": ("reports.solution_files", "reports.output"),
    "plots": ("reports.figures", "reports.style"),
    "overview": ("apps.overview",),
    "paper": ("apps.paper",),
    "replay": ("sim.replay",),
    "replay_report": ("sim.replay_report",),
}


class _MovedModule(types.ModuleType):
    """Stand-in for an old module: forwards attribute look-ups to the new modules."""

    _targets: Sequence[str] = ()

    def __getattr__(self, name: str) -> Any:
        for target in self._targets:
            module = importlib.import_module(f"{PACKAGE}.{target}")
            if hasattr(module, name):
                return getattr(module, name)
        raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")

    def __dir__(self) -> list[str]:
        names: set[str] = set()
        for target in self._targets:
            names.update(dir(importlib.import_module(f"{PACKAGE}.{target}")))
        return sorted(names)


class _Loader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        module = _MovedModule(spec.name)
        module._targets = MOVED[spec.name.rsplit(".", 1)[1]]
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        new = ", ".join(f"{PACKAGE}.{t}" for t in MOVED[module.__name__.rsplit(".", 1)[1]])
        warnings.warn(f"{module.__name__} is deprecated and will be removed in the next release; "
                      f"use {new}", DeprecationWarning, stacklevel=2)


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: Any = None,
                  target: Any = None) -> importlib.machinery.ModuleSpec | None:
        head, _, tail = fullname.rpartition(".")
        if head != PACKAGE or tail not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Loader())


def install() -> None:
    """Register the finder once (called by the package's ``__init__``)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
