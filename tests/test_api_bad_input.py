"""Bad input: a 422 naming the field (and what is allowed), never a 5xx, and nothing changes."""

import json

import pytest

CREATE = "/api/v1/patients"
GOOD = {"mrn": "BAD-INPUT", "name": "Bad Input", "side": "left"}


def _raw(text: str) -> dict:
    return {"content": text.encode("utf-8", "surrogatepass"),
            "headers": {"Content-Type": "application/json"}}


CASES = [
    ("POST", CREATE, _raw("{not json"), "body"),
    ("POST", CREATE, _raw(json.dumps({**GOOD, "height_m": "NaN"}).replace('"NaN"', "NaN")),
     "height_m"),
    ("POST", CREATE, _raw(json.dumps({**GOOD, "mass_kg": 1e400})), "mass_kg"),
    ("POST", CREATE, _raw('{"mrn": "X", "name": "\\ud800", "side": "left"}'), "name"),
    ("POST", CREATE, {"json": {**GOOD, "name": "a\x00b"}}, "name"),
    ("POST", CREATE, {"json": {**GOOD, "colour": "blue"}}, "colour"),
    ("POST", CREATE, {"json": {**GOOD, "side": "up"}}, "side"),
    ("POST", CREATE, {"json": {**GOOD, "birth_date": "2999-01-01"}}, "birth_date"),
    ("POST", CREATE, {"json": {**GOOD, "forearm_m": -0.2}}, "forearm_m"),
    ("POST", CREATE, {"json": {"name": "No MRN", "side": "left"}}, "mrn"),
    ("POST", CREATE, {"json": [GOOD]}, "body"),
    ("POST", CREATE, {"json": {**GOOD, "mrn": "x" * 65}}, "mrn"),
    ("GET", "/api/v1/patients/99999999999999999999999", {}, "pid"),
    ("GET", "/api/v1/patients/0", {}, "pid"),
    ("GET", "/api/v1/patients/abc", {}, "pid"),
    ("GET", "/api/v1/patients?limit=0", {}, "limit"),
    ("GET", "/api/v1/patients?offset=-1", {}, "offset"),
    ("GET", "/api/v1/patients?q=" + "x" * 201, {}, "q"),
    ("POST", "/api/v1/robots/exo6/fk", {"json": {"q_deg": ["a"] * 6}}, "q_deg.0"),
    ("POST", "/api/v1/robots/exo6/fk", {"json": {"q_deg": []}}, "q_deg"),
    ("POST", "/api/v1/robots/exo7/ik", {"json": {"position_m": [0, 0], "xyz_fixed_rad": [0] * 3}},
     "position_m"),
    ("POST", "/api/v1/robots/exo7/error-analysis",
     {"json": {"length_error_mm": -1, "angle_error_rad": 0.01}}, "length_error_mm"),
    ("POST", "/api/v1/robots/exo7/error-analysis",
     {"json": {"length_error_mm": 0.1, "angle_error_rad": 0.01, "monte_carlo_draws": 5000,
               "samples": 20000}}, "body"),
    ("POST", "/api/v1/robots/exo7/error-analysis",
     {"json": {"length_error_mm": 0.1, "angle_error_rad": 0.01, "mode": "guess"}}, "mode"),
    ("GET", "/api/v1/prescriptions/1/trajectory?rate_hz=0", {}, "rate_hz"),
    ("GET", "/api/v1/prescriptions/1/trajectory?rate_hz=inf", {}, "rate_hz"),
    ("GET", "/api/v1/exercises?robot=exo9", {}, "robot"),
]


@pytest.mark.parametrize("method, path, request_kw, field", CASES,
                         ids=[f"{m} {p[:40]} -> {f}" for m, p, _, f in CASES])
def test_bad_input_is_422_naming_the_field(api, method, path, request_kw, field):
    reply = api["clinician"].request(method, path, **request_kw)
    body = reply.json()
    assert reply.status_code == 422, reply.text
    assert body["field"] == field and body["allowed"] and field in body["detail"]


def test_bad_input_changes_nothing(api, api_server):
    db = api_server.storage.connect()
    before = [db.execute(f"SELECT count(*) FROM {t}").fetchone()[0]
              for t in ("patients", "audit_log", "rom_profiles")]
    for method, path, request_kw, _ in CASES:
        api["clinician"].request(method, path, **request_kw)
    after = [db.execute(f"SELECT count(*) FROM {t}").fetchone()[0]
             for t in ("patients", "audit_log", "rom_profiles")]
    assert after == before
    if api_server.storage.engine == "sqlite":        # PostgreSQL has no file to corrupt
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    db.close()


def test_a_body_too_deep_or_too_large_is_refused_not_crashed(api):
    deep = api["clinician"].post(CREATE, **_raw("[" * 200_000))
    large = api["clinician"].post(CREATE, **_raw('"' + "x" * (5 * 1024 * 1024) + '"'))
    assert deep.status_code in (400, 422) and large.status_code == 413
    assert api["clinician"].get("/api/v1/patients").status_code == 200


def test_a_password_in_a_bad_body_is_not_echoed(api):
    reply = api["admin"].post("/api/v1/users", json={"username": "echo", "password": "short",
                                                     "role": "viewer"})
    assert reply.status_code == 422 and reply.json()["field"] == "password"
    assert "short" not in reply.text
