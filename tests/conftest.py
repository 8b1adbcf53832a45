"""Shared fixtures: tiny, one per concept; and the markers every test gets by what it is.

Markers (all run by default, as CI runs them; for a quick run while developing,
``pytest -m "not browser and not realtime and not slow"``):
- ``browser``: drives the real Chromium (uses the ``page`` fixture);
- ``realtime``: runs a real-time loop against the wall clock (real-time twin sessions, the
  CANopen drives on the virtual bus, the stop path under load): timing-sensitive by nature;
- ``slow``: takes more than about 10 s on the reference machine (listed below by file).
"""

import numpy as np
import pytest

from app.kinematics import load_robot

REALTIME_FILES = {
    "test_api_motion_authority.py", "test_api_sessions.py", "test_api_stop_before_motion.py",
    "test_api_stop_path_under_load.py", "test_controller_blocks.py", "test_recorder_under_lock.py",
    "test_server_crash.py", "test_storage_sessions.py", "test_twin_realtime.py",
    "test_sessions_no_lost_stop.py",
} | {f"test_drives_{name}.py" for name in (
    "csp_streaming", "detection", "fault_reset", "fault_stops", "start_state", "startup",
    "torque_modes", "transmit")}
SLOW_FILES = {f"test_{name}.py" for name in (
    "api_sample_export_long", "stop_at_the_caps", "server_crash", "cli_server", "api_fuzz",
    "installed_wheel", "api_stop_path_under_load", "recorder_under_lock", "drives_detection")}


def pytest_collection_modifyitems(items):
    for item in items:
        name = item.path.name
        if "page" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)
        if name in REALTIME_FILES:
            item.add_marker(pytest.mark.realtime)
        if name in SLOW_FILES:
            item.add_marker(pytest.mark.slow)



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
