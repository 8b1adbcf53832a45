"""Fuzzing: schemathesis generates requests from /openapi.json against the real server.

Authenticated (a write token) and anonymous, valid and invalid data, every operation: no 5xx
(the motion routes may answer 503: this server runs without its controller; the posture routes
too: it runs without its 3D view) and every response
fits the documented status codes, content types and schemas. Five examples per operation and
mode keep it to a few hundred requests.
"""

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (content_type_conformance,
                                               response_schema_conformance,
                                               status_code_conformance)

from tests.api_server import seeded_server

CHECKS = [status_code_conformance, content_type_conformance, response_schema_conformance]
MOTION = ("/api/v1/prescriptions/{pid}/sessions", "/api/v1/controller/resume",
          "/api/v1/sessions/{sid}/stop", "/api/v1/estop")     # stops: 503, not delivered
VIEWER_OFF = ("/api/v1/viewer/postures", "/api/v1/viewer/postures/{scene_id}")   # 503
PUBLIC = ("/api/v1/auth/login", "/fhir/metadata", "/fhir/.well-known/smart-configuration",
          "/fhir/token")
EXAMPLES = settings(max_examples=5, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module")
def fuzz_server(tmp_path_factory):
    """A server of its own: fuzzed writes and failed log-ins stay away from the other tests."""
    server = seeded_server(tmp_path_factory.mktemp("fuzz"))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def operations(fuzz_server):
    headers = {"Authorization": f"Bearer {fuzz_server.tokens['write_token']}"}
    document = httpx.get(fuzz_server.url + "/openapi.json", headers=headers).json()
    schema = schemathesis.openapi.from_dict(document)
    schema.config.update(base_url=fuzz_server.url)
    found = [result.ok() for result in schema.get_all_operations()]
    assert len(found) >= 28
    return found


def _fuzz(operation, mode: GenerationMode, headers: dict, *, anonymous: bool) -> list:
    seen = []

    @given(case=operation.as_strategy(generation_mode=mode))
    @EXAMPLES
    def run(case):
        if anonymous:                     # schemathesis fills in the documented credentials
            case.cookies = {}
            case.headers = {k: v for k, v in (case.headers or {}).items()
                            if k.lower() not in ("authorization", "x-csrf-token")}
        response = case.call(headers=headers, timeout=60)
        checks = (CHECKS if operation.path in MOTION + VIEWER_OFF
                  else [not_a_server_error, *CHECKS])
        case.validate_response(response, checks=checks)
        assert response.status_code != 500, response.text
        if anonymous and operation.path not in PUBLIC:
            assert response.status_code == 401, response.text
        seen.append(response.status_code)

    run()
    return seen



@pytest.mark.fuzz
@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE],
                         ids=["valid", "invalid"])
def test_authenticated_requests_never_break_the_server_or_the_schema(operations, fuzz_server,
                                                                      mode):
    headers = {"Authorization": f"Bearer {fuzz_server.tokens['write_token']}"}
    statuses = [s for operation in operations for s in _fuzz(operation, mode, headers,
                                                             anonymous=False)]
    assert len(statuses) >= 100


@pytest.mark.fuzz
@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE],
                         ids=["valid", "invalid"])
def test_anonymous_requests_are_refused_within_the_schema(operations, mode):
    statuses = [s for operation in operations for s in _fuzz(operation, mode, {},
                                                             anonymous=True)]
    assert len(statuses) >= 100


@pytest.mark.fuzz
def test_the_fuzzed_database_is_intact_afterwards(fuzz_server, operations):
    db = fuzz_server.storage.connect()
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert db.execute("PRAGMA foreign_key_check").fetchall() == []
