"""SMART Backend Services against the real server, with real keys and PyJWT: a client
registered with a public key gets an access token for a signed assertion and reads Patient and
Observation within its scopes; replayed, wrongly signed, expired and out-of-grant requests are
refused with OAuth error bodies; the access token opens /fhir only. (Scopes per interaction on
stored Observations: tests/test_fhir_smart_scopes.py.)"""

import json
from contextlib import closing
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import jwt
import pytest
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric import ec, rsa
from fhir.resources.R4B import get_fhir_model_class

from app.cli import main
from tests.api_server import client_for, seeded_server
from tests.report_sessions import new_patient
from tests.smart_clients import SCOPES, ask, assertion, pem, token_url


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    made = seeded_server(tmp_path_factory.mktemp("smart"))
    yield made
    made.stop()


@pytest.fixture(scope="module")
def patient_id(server):
    with closing(client_for(server, "clinician")) as clinician:
        pid = new_patient(clinician, name="Smart Patient")
        assert clinician.patch(f"/api/v1/patients/{pid}", json={"sex": "female"}).status_code \
            == 200
    return pid


@pytest.fixture(scope="module")
def rsa_key():
    return rsa.generate_private_key(public_exponent=65537, key_size=2048)


@pytest.fixture(scope="module")
def registered(server, rsa_key, tmp_path_factory):
    """A client registered on the command line with its PEM public key: (client_id, kid)."""
    key_file = tmp_path_factory.mktemp("keys") / "analytics.pub.pem"
    key_file.write_text(pem(rsa_key))
    assert main(["fhir-clients", "add", "analytics", "--public-key", str(key_file),
                 "--scopes", *SCOPES, "--db", str(server.settings.db_path)]) == 0
    with closing(client_for(server, "admin")) as admin:
        [client] = [c for c in admin.get("/api/v1/fhir-clients").json()["clients"]
                    if c["name"] == "analytics"]
    return client["client_id"], client["jwks"]["keys"][0]["kid"]


def test_the_smart_configuration_is_public_and_names_the_token_endpoint(server):
    reply = httpx.get(server.url + "/fhir/.well-known/smart-configuration")
    assert reply.status_code == 200
    config = reply.json()
    assert config["token_endpoint"] == token_url(server)
    assert config["token_endpoint_auth_methods_supported"] == ["private_key_jwt"]
    assert set(config["token_endpoint_auth_signing_alg_values_supported"]) == {"RS384", "ES384"}
    assert "client-confidential-asymmetric" in config["capabilities"]


def test_a_registered_client_reads_patient_and_observation_with_its_token(server, registered,
                                                                            rsa_key,
                                                                            patient_id):
    client_id, kid = registered
    reply = ask(server, assertion(client_id, rsa_key, kid, token_url(server)))
    assert reply.status_code == 200, reply.text
    answer = reply.json()
    assert answer["token_type"] == "bearer" and 0 < answer["expires_in"] <= 300
    assert answer["scope"].split() == SCOPES
    assert reply.headers["cache-control"] == "no-store"
    headers = {"Authorization": f"Bearer {answer['access_token']}"}
    patient = httpx.get(f"{server.url}/fhir/Patient/{patient_id}", headers=headers)
    assert patient.status_code == 200, patient.text
    get_fhir_model_class("Patient").model_validate(patient.json())
    assert patient.json()["gender"] == "female"
    observations = httpx.get(f"{server.url}/fhir/Observation", headers=headers,
                             params={"patient": patient_id})
    assert observations.status_code == 200 and observations.json()["type"] == "searchset"
    # outside its scopes: Procedure; and the console API does not know a SMART token
    refused = httpx.get(f"{server.url}/fhir/Procedure", headers=headers)
    assert refused.status_code == 403
    assert "system/Procedure.rs" in refused.json()["issue"][0]["diagnostics"]
    assert 'insufficient_scope' in refused.headers["www-authenticate"]
    assert httpx.get(f"{server.url}/api/v1/patients", headers=headers).status_code == 401
    # the console's own bearer tokens keep working: for the REST API, and (scope fhir) /fhir
    with closing(client_for(server, "read_token")) as console_reader:
        assert console_reader.get("/api/v1/patients").status_code == 200
        assert console_reader.get(f"/api/v1/patients/{patient_id}").json()["sex"] == "female"
    with closing(client_for(server, "fhir_token")) as console_fhir:
        assert console_fhir.get(f"/fhir/Patient/{patient_id}").json()["gender"] == "female"


def test_a_replayed_assertion_is_refused(server, registered, rsa_key):
    client_id, kid = registered
    signed = assertion(client_id, rsa_key, kid, token_url(server))
    assert ask(server, signed).status_code == 200
    again = ask(server, signed)
    assert again.status_code == 401 and again.json()["error"] == "invalid_client"
    assert "was used before" in again.json()["error_description"]


def test_an_assertion_signed_with_another_key_is_refused(server, registered):
    client_id, kid = registered
    other = rsa.generate_private_key(public_exponent=65537, key_size=2048)
    reply = ask(server, assertion(client_id, other, kid, token_url(server)))
    assert reply.status_code == 401 and reply.json()["error"] == "invalid_client"
    assert "signature does not verify" in reply.json()["error_description"]


def test_an_expired_assertion_is_refused(server, registered, rsa_key):
    client_id, kid = registered
    reply = ask(server, assertion(client_id, rsa_key, kid, token_url(server), exp_in_s=-60))
    assert reply.status_code == 401 and reply.json()["error"] == "invalid_client"
    assert "expired" in reply.json()["error_description"]
    too_long = ask(server, assertion(client_id, rsa_key, kid, token_url(server),
                                     exp_in_s=3600))
    assert too_long.status_code == 401 and "at most 300 s" in too_long.json()[
        "error_description"]


def test_a_scope_outside_the_grant_is_refused(server, registered, rsa_key):
    client_id, kid = registered
    reply = ask(server, assertion(client_id, rsa_key, kid, token_url(server)),
                scope="system/Patient.rs system/DiagnosticReport.rs")
    assert reply.status_code == 400 and reply.json()["error"] == "invalid_scope"
    assert "system/DiagnosticReport.rs is outside" in reply.json()["error_description"]
    writes = ask(server, assertion(client_id, rsa_key, kid, token_url(server)),
                 scope="system/Patient.cruds")
    assert writes.status_code == 400 and writes.json()["error"] == "invalid_scope"


@pytest.mark.parametrize("change, error", [
    ({"grant_type": "password"}, "unsupported_grant_type"),
    ({"client_assertion_type": "urn:x"}, "invalid_request"),
    ({"client_assertion": "not.a.jwt"}, "invalid_request"),
])
def test_malformed_token_requests_get_oauth_errors(server, change, error):
    form = {"grant_type": "client_credentials", "scope": "system/Patient.rs",
            "client_assertion_type": "urn:ietf:params:oauth:client-assertion-type:jwt-bearer",
            "client_assertion": "a.b.c", **change}
    reply = httpx.post(token_url(server), data=form)
    assert reply.status_code == 400 and reply.json()["error"] == error
    assert reply.json()["error_description"]


def test_an_unknown_client_and_a_wrong_audience_are_refused(server, registered, rsa_key):
    client_id, kid = registered
    unknown = ask(server, assertion("no-such-client", rsa_key, kid, token_url(server)))
    assert unknown.status_code == 401 and unknown.json()["error"] == "invalid_client"
    elsewhere = ask(server, assertion(client_id, rsa_key, kid, "https://elsewhere/token"))
    assert elsewhere.status_code == 401 and "aud must be" in elsewhere.json()[
        "error_description"]


def test_an_expired_access_token_is_refused(server, registered, rsa_key, patient_id):
    client_id, kid = registered
    access = ask(server, assertion(client_id, rsa_key, kid, token_url(server))).json()
    db = server.storage.connect()
    db.execute("UPDATE fhir_access_tokens SET expires_unix = ?", (time.time() - 1,))
    db.conn.commit()
    db.close()
    reply = httpx.get(f"{server.url}/fhir/Patient/{patient_id}",
                      headers={"Authorization": f"Bearer {access['access_token']}"})
    assert reply.status_code == 401 and "expired" in reply.json()["issue"][0]["diagnostics"]


class _Jwks(BaseHTTPRequestHandler):
    body = b"{}"

    def do_GET(self):
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.end_headers()
        self.wfile.write(self.body)

    def log_message(self, *args):
        pass


def test_a_client_registered_by_jwks_url_signs_es384(server, patient_id, capsys):
    key = ec.generate_private_key(ec.SECP384R1())
    jwk = jwt.algorithms.ECAlgorithm.to_jwk(key.public_key(), as_dict=True)
    _Jwks.body = json.dumps({"keys": [{**jwk, "kid": "ec-1", "alg": "ES384"}]}).encode()
    jwks_server = ThreadingHTTPServer(("127.0.0.1", 0), _Jwks)
    threading.Thread(target=jwks_server.serve_forever, daemon=True).start()
    try:
        with closing(client_for(server, "admin")) as admin:
            made = admin.post("/api/v1/fhir-clients", json={
                "name": "registry", "scopes": ["system/*.rs"],
                "jwks_url": f"http://127.0.0.1:{jwks_server.server_port}/jwks.json"})
            assert made.status_code == 201, made.text
            bad = admin.post("/api/v1/fhir-clients", json={
                "name": "bad", "scopes": ["patient/*.rs"], "jwks_url": "https://x.example"})
            assert bad.status_code == 422
        client_id = made.json()["client_id"]
        reply = ask(server, assertion(client_id, key, "ec-1", token_url(server), alg="ES384"),
                    scope="system/*.rs")
        assert reply.status_code == 200, reply.text
        capsys.readouterr()
        assert main(["fhir-clients", "add", "registry-cli", "--jwks-url",
                     f"http://127.0.0.1:{jwks_server.server_port}/jwks.json", "--scopes",
                     "system/Patient.rs", "--db", str(server.settings.db_path)]) == 0
        cli_client = capsys.readouterr().out.strip()
        by_cli = ask(server, assertion(cli_client, key, "ec-1", token_url(server),
                                       alg="ES384"), scope="system/Patient.rs")
        assert by_cli.status_code == 200 and by_cli.json()["scope"] == "system/Patient.rs"
        headers = {"Authorization": f"Bearer {reply.json()['access_token']}"}
        assert httpx.get(f"{server.url}/fhir/Procedure", headers=headers).status_code == 200
        # an RS384 assertion naming this EC key is refused (no algorithm confusion)
        other = rsa.generate_private_key(public_exponent=65537, key_size=2048)
        confused = ask(server, assertion(client_id, other, "ec-1", token_url(server)),
                       scope="system/*.rs")
        assert confused.status_code == 401 and "does not fit" in confused.json()[
            "error_description"]
    finally:
        jwks_server.shutdown()


def test_registration_refuses_private_keys_and_unknown_scopes(server, rsa_key, tmp_path):
    private = tmp_path / "private.pem"
    private.write_bytes(rsa_key.private_bytes(serialization.Encoding.PEM,
                                              serialization.PrivateFormat.PKCS8,
                                              serialization.NoEncryption()))
    db = ["--db", str(server.settings.db_path)]
    assert main(["fhir-clients", "add", "leaky", "--public-key", str(private),
                 "--scopes", "system/*.rs", *db]) == 2
    public = tmp_path / "public.pem"
    public.write_text(pem(rsa_key))
    assert main(["fhir-clients", "add", "odd", "--public-key", str(public),
                 "--scopes", "system/Medication.rs", *db]) == 2
    assert main(["fhir-clients", "add", "odd", "--public-key", str(public),
                 "--jwks-url", "https://x", "--scopes", "system/*.rs", *db]) == 2

