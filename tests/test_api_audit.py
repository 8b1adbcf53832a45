"""Every state-changing request writes exactly one audit row; refused ones none; no secrets."""

import httpx
import pytest

from app.storage.audit import list_audit
from tests.api_server import PASSWORD, login


@pytest.fixture
def audit_db(api_server):
    return api_server.storage.connect()


def _count(db) -> int:
    return db.execute("SELECT count(*) FROM audit_log").fetchone()[0]


def _one_row(db, before_count):
    assert _count(db) == before_count + 1
    return list_audit(db, limit=1)[0]


def test_each_write_writes_one_row_naming_who_what_and_which_patient(api, audit_db):
    clinician, admin = api["clinician"], api["admin"]
    n = _count(audit_db)
    patient = clinician.post("/api/v1/patients", json={"mrn": "AUD-1", "name": "Audit",
                                                       "side": "right"}).json()
    row = _one_row(audit_db, n)
    assert (row["principal_kind"], row["principal_name"], row["role"], row["action"],
            row["method"], row["path"], row["patient_id"], row["before"]) == (
        "user", "clinician", "clinician", "patient.create", "POST", "/api/v1/patients",
        patient["id"], None)
    assert row["after"]["mrn"] == "AUD-1"

    n = _count(audit_db)
    api["write_token"].patch(f"/api/v1/patients/{patient['id']}", json={"name": "Audited"})
    row = _one_row(audit_db, n)
    assert (row["principal_kind"], row["principal_name"], row["action"]) == (
        "token", "write_token", "patient.update")
    assert (row["before"]["name"], row["after"]["name"]) == ("Audit", "Audited")

    n = _count(audit_db)
    clinician.put(f"/api/v1/patients/{patient['id']}/rom", json={"robot": "exo6"})
    assert _one_row(audit_db, n)["action"] == "rom.save"

    n = _count(audit_db)
    prescription = clinician.post(f"/api/v1/patients/{patient['id']}/prescriptions",
                                  json={"robot": "exo6", "exercise": "elbow_lift"}).json()
    row = _one_row(audit_db, n)
    assert (row["action"], row["patient_id"], row["after"]["id"]) == (
        "prescription.create", patient["id"], prescription["id"])

    n = _count(audit_db)
    user = admin.post("/api/v1/users", json={"username": "audited", "password": PASSWORD,
                                             "role": "viewer"}).json()
    assert _one_row(audit_db, n)["action"] == "user.create"
    n = _count(audit_db)
    admin.patch(f"/api/v1/users/{user['id']}", json={"role": "clinician",
                                                     "password": PASSWORD + "!"})
    row = _one_row(audit_db, n)
    assert (row["before"]["role"], row["after"]["role"], row["after"]["new_credentials"]) == (
        "viewer", "clinician", True)


def test_tokens_logins_and_logouts_are_audited(api, api_server, audit_db):
    n = _count(audit_db)
    token = api["admin"].post("/api/v1/tokens", json={"name": "ehr", "scopes": ["fhir"]}).json()
    assert _one_row(audit_db, n)["after"]["scopes"] == ["fhir"]
    n = _count(audit_db)
    api["admin"].delete(f"/api/v1/tokens/{token['id']}")
    assert _one_row(audit_db, n)["action"] == "token.revoke"
    n = _count(audit_db)
    client = login(api_server.url, "viewer")
    assert _one_row(audit_db, n)["action"] == "auth.login"
    n = _count(audit_db)
    client.post("/api/v1/auth/logout")
    assert _one_row(audit_db, n)["action"] == "auth.logout"
    n = _count(audit_db)
    httpx.post(api_server.url + "/api/v1/auth/login", json={"username": "viewer",
                                                            "password": "not it at all"})
    row = _one_row(audit_db, n)
    assert (row["action"], row["principal_kind"]) == ("auth.login_failed", "anonymous")


def test_refused_and_read_only_requests_write_nothing(api, audit_db):
    n = _count(audit_db)
    api["viewer"].post("/api/v1/patients", json={"mrn": "NO", "name": "No", "side": "left"})
    api["anonymous"].post("/api/v1/patients", json={"mrn": "NO", "name": "No", "side": "left"})
    api["clinician"].post("/api/v1/patients", json={"mrn": "NO", "name": "No", "side": "up"})
    api["clinician"].patch("/api/v1/patients/999999", json={"name": "x"})
    api["viewer"].get("/api/v1/patients")
    api["viewer"].post("/api/v1/robots/exo6/fk", json={"q_deg": [0] * 6})
    assert _count(audit_db) == n


def test_no_secret_reaches_the_audit_log(api, api_server, audit_db):
    secret_password = "a very secret password 42"
    api["admin"].post("/api/v1/users", json={"username": "secretive", "password":
                                             secret_password, "role": "viewer"})
    token = api["admin"].post("/api/v1/tokens", json={"name": "secret"}).json()["token"]
    client = login(api_server.url, "secretive", secret_password)
    client.post("/api/v1/auth/logout")
    text = " ".join(str(v) for row in audit_db.execute("SELECT * FROM audit_log").fetchall()
                    for v in row)
    for secret in (secret_password, token, client.headers["X-CSRF-Token"], "$argon2"):
        assert secret not in text
