"""Shared fixtures for the GelSight sensor tests."""

import numpy as np
import pytest

from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContactModel
from aerotact.sensors.gelsight.markers import make_marker_grid
from aerotact.sensors.gelsight.sensor import GelSightModel


@pytest.fixture(scope="session")
def config() -> GelSightConfig:
    return GelSightConfig()


@pytest.fixture(scope="session")
def contact_model(config: GelSightConfig) -> GelContactModel:
    return GelContactModel(config)


@pytest.fixture(scope="session")
def grid(config: GelSightConfig):
    return make_marker_grid(config, np.random.default_rng(0))


@pytest.fixture(scope="session")
def model() -> GelSightModel:
    return GelSightModel(seed=0)
