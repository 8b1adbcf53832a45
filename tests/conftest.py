"""Shared fixtures: tiny, one per concept."""

import numpy as np
import pytest

from app.kinematics import load_robot


@pytest.fixture(params=["exo6", "exo7"])
def robot(request):
    return load_robot(request.param)


@pytest.fixture
def exo6():
    return load_robot("exo6")


@pytest.fixture
def exo7():
    return load_robot("exo7")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


from tests.api_server import api, api_server  # noqa: E402,F401  (the real server, shared)
from tests.postgres_cluster import postgres_cluster  # noqa: E402,F401  (throw-away PostgreSQL)
from tests.storage_fixtures import (migrated_db, migrated_storage,  # noqa: E402,F401
                                    sqlite_storage)
from tests.fhir_population import population  # noqa: E402,F401  (20 patients, 59 sessions)
