import pytest

from .golden_flights import golden_knn


@pytest.fixture(scope="session")
def knn():
    """A small kNN on 150 simulated presses (K = 10), with a typical per-axis test RMSE."""
    return golden_knn()
