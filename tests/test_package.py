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
