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
    assert (
        callable(capaman_nlp.solve)
        and callable(capaman_nlp.sensitivity)
        and callable(capaman_nlp.sweep)
    )


def test_the_public_api_is_small_and_eager():
    """What a user calls is imported with the package (visible to IDEs, no lazy loader);
    the physics, the NLP and the writers are reached through their subpackages.
    """
    assert not hasattr(capaman_nlp, "__getattr__")
    assert set(capaman_nlp.__all__) == {
        "CapamanError",
        "OutputError",
        "ProblemError",
        "SolverError",
        "UnreachablePoseError",
        "Problem",
        "load_problem",
        "problem_from_dict",
        "solve",
        "Planner",
        "SolveOptions",
        "GASettings",
        "Solution",
        "Status",
        "Metrics",
        "Verification",
        "Sensitivity",
        "load_solution",
        "save_solution",
        "sweep",
        "sensitivity",
    }
    assert all(name in vars(capaman_nlp) for name in capaman_nlp.__all__)


def test_importing_the_package_leaves_the_heavy_optional_modules_alone():
    import subprocess
    import sys

    code = (
        "import sys, capaman_nlp; "
        "heavy = [m for m in ('matplotlib', 'mujoco', 'distributed', 'tqdm') "
        "if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"


def test_the_command_line_leaves_the_modules_it_does_not_use_alone():
    """``--help`` and a quiet solve import neither matplotlib nor MuJoCo, Dask or tqdm
    (the figures' worker imports matplotlib in its own process).
    """
    import subprocess
    import sys

    code = (
        "import sys, capaman_nlp.cli as c; c.build_parser(); "
        "print([m for m in ('matplotlib', 'mujoco', 'distributed', 'tqdm') if m in sys.modules])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"
