"""Shared fixtures: the two paper machines and randomly drawn other machines (plain
helper functions are in helpers.py).
"""

from __future__ import annotations

import os

# One BLAS thread per process: the suite runs one pytest-xdist worker per core, and a second
# OpenBLAS thread in each would fight the other worker for its core (the default suite took
# 139 s with them and 123 s without, one run each on this 2-core machine).
# Set before numpy is first imported; a value the caller gives is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402
from helpers import PROBLEMS, random_machine  # noqa: E402

from capaman_nlp import load_problem  # noqa: E402


@pytest.fixture(scope="session")
def proto():
    return load_problem(PROBLEMS / "capaman_prototype.yaml")


@pytest.fixture(scope="session")
def robust():
    return load_problem(PROBLEMS / "robust_hypothetical.yaml")


@pytest.fixture(params=["proto", "robust", 1, 2, 3], scope="module")
def machine(request):
    """The paper's two machines and three random ones (other sizes, r_p != r_b)."""
    if isinstance(request.param, int):
        return random_machine(request.param)
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="session")
def compiled_cache(tmp_path_factory):
    """A cache as ``python -m capaman_nlp compile --model simplified`` leaves it (both
    libraries at the default flags, each with its record), made once a session: the user's
    cache is brought up to date (nothing to do when it is warm) and the two libraries are
    copied, so that the tests which damage or extend such a cache start from a copy instead
    of compiling C again. The builds from cold are tested on their own, in empty caches.
    """
    import shutil

    from capaman_nlp.transcription.compiled import build_library
    from capaman_nlp.transcription.compiled.checksums import record_path

    cache = tmp_path_factory.mktemp("compiled") / "cache"
    cache.mkdir()
    for second_order in (False, True):
        library, _ = build_library("simplified", second_order)
        for path in (library, record_path(library)):
            shutil.copy2(path, cache / path.name)
    return cache
