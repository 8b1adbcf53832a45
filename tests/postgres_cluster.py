"""The tests' throw-away PostgreSQL cluster (:mod:`app.storage.scratch_cluster`): the real
engine, no mock, session-scoped. Missing PostgreSQL binaries FAIL the tests that need it, with
the reason: a skipped engine would pass for a tested one."""

import pytest

from app.storage.scratch_cluster import ClusterUnavailable, start_cluster, stop_cluster


@pytest.fixture(scope="session")
def postgres_cluster():
    try:
        cluster = start_cluster()
    except ClusterUnavailable as exc:
        pytest.fail(f"{exc}; the tests run every storage, API and migration test on "
                    "PostgreSQL too", pytrace=False)
    yield cluster
    stop_cluster(cluster)
