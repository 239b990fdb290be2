"""Root pytest configuration: legacy numpy printing, as Landlab does, so doctests read the same on numpy 1 and 2."""
import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _legacy_print(doctest_namespace):
    np.set_printoptions(legacy="1.25")
    yield
