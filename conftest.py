"""Root pytest configuration: legacy numpy printing, as Landlab does, so doctests read the
same on numpy 1 and 2."""
import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _legacy_print(doctest_namespace):
    np.set_printoptions(legacy="1.25")
    yield


def pytest_collection_modifyitems(items):
    """Tutorial notebooks (run by nbmake) take minutes: they count as ``slow``."""
    for item in items:
        if item.path.suffix == ".ipynb":
            item.add_marker(pytest.mark.slow)
