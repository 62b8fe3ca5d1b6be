"""Shared fixtures."""
import numpy as np
import pytest

STRUCTURE_NAMES = ("S0", "S1", "S2", "S3", "S4")


@pytest.fixture
def rng():
    """A fixed-seed generator, so every test is reproducible."""
    return np.random.default_rng(20240108)
