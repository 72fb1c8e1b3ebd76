"""The package's public names: importable in any order, and what they say they are."""
import importlib
import pkgutil

import capaman_nlp


def test_public_names_survive_importing_every_submodule():
    for m in pkgutil.iter_modules(capaman_nlp.__path__):
        if m.name != "__main__":
            importlib.import_module(f"capaman_nlp.{m.name}")
    for name in capaman_nlp.__all__:
        obj = getattr(capaman_nlp, name)
        assert not isinstance(obj, type(capaman_nlp)), f"capaman_nlp.{name} is a module"
    assert callable(capaman_nlp.solve) and callable(capaman_nlp.sensitivity) and callable(capaman_nlp.sweep)


def test_old_module_paths_still_work_with_a_deprecation_warning():
    import sys
    import warnings

    from capaman_nlp.model.kinematics import platform_pose
    from capaman_nlp.planning.ipopt import Planner
    from capaman_nlp.reports.solution_files import save_solution

    for old in ("capaman_nlp.solver", "capaman_nlp.kinematics", "capaman_nlp.results"):
        sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from capaman_nlp.kinematics import platform_pose as old_pose
        from capaman_nlp.results import save_solution as old_save
        from capaman_nlp.solver import Planner as old_planner
    assert old_pose is platform_pose and old_planner is Planner and old_save is save_solution
    messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    assert any("capaman_nlp.solver is deprecated" in m and "capaman_nlp.planning.ipopt" in m for m in messages)
    assert len(messages) == 3
    try:
        from capaman_nlp.solver import no_such_name  # noqa: F401
    except ImportError:
        pass
    else:
        raise AssertionError("a name that never existed must not import")
