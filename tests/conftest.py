"""Shared fixtures: the two paper machines and randomly drawn other machines (plain
helper functions are in helpers.py).
"""

from __future__ import annotations

import pytest
from helpers import PROBLEMS, random_machine

from capaman_nlp import load_problem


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
