"""SMART v2 scopes per resource type and interaction, on the population's stored sessions: an
EC P-384 PEM registered through the admin route, ES384 assertions, tokens whose scopes grant
read but not search, or search but not read."""

from contextlib import closing

import httpx
from cryptography.hazmat.primitives.asymmetric import ec
from fhir.resources.R4B import get_fhir_model_class

from tests.api_server import client_for
from tests.smart_clients import ask, assertion, pem, token_url


def test_scopes_are_enforced_per_resource_type_and_interaction_on_real_observations(
        population):
    server, pid = population.server, population.patients[3]
    key = ec.generate_private_key(ec.SECP384R1())
    with closing(client_for(server, "admin")) as admin:
        made = admin.post("/api/v1/fhir-clients", json={
            "name": "per-interaction", "public_key": pem(key),
            "scopes": ["system/Patient.r", "system/Observation.rs", "system/Procedure.s"]})
        assert made.status_code == 201, made.text
        assert admin.post("/api/v1/fhir-clients", json={
            "name": "clerk", "public_key": pem(key), "scopes": ["system/*.rs"]},
            headers={"X-CSRF-Token": "wrong"}).status_code in (401, 403)
    client_id, kid = made.json()["client_id"], made.json()["jwks"]["keys"][0]["kid"]
    assert made.json()["jwks"]["keys"][0]["alg"] == "ES384"

    def reader(scope: str) -> httpx.Client:
        reply = ask(server, assertion(client_id, key, kid, token_url(server), alg="ES384"),
                    scope=scope)
        assert reply.status_code == 200, reply.text
        return httpx.Client(base_url=server.url, timeout=30, headers={
            "Authorization": f"Bearer {reply.json()['access_token']}"})

    with closing(reader("system/Patient.r system/Observation.rs system/Procedure.s")) as ehr:
        patient = ehr.get(f"/fhir/Patient/{pid}")
        assert patient.status_code == 200
        get_fhir_model_class("Patient").model_validate(patient.json())
        assert patient.json().get("gender") == population.sex[pid]
        found = ehr.get("/fhir/Observation", params={"patient": pid}).json()
        assert found["total"] > 0
        first = found["entry"][0]["resource"]
        observation = ehr.get(f"/fhir/Observation/{first['id']}")
        assert observation.status_code == 200 and observation.json() == first
        get_fhir_model_class("Observation").model_validate(observation.json())
        procedures = ehr.get("/fhir/Procedure", params={"patient": pid})
        assert procedures.status_code == 200 and procedures.json()["total"] == 3
        sid = procedures.json()["entry"][0]["resource"]["id"]
        no_read = ehr.get(f"/fhir/Procedure/{sid}")                 # s without r
        assert no_read.status_code == 403
        assert "the 'r' permission" in no_read.json()["issue"][0]["diagnostics"]
        assert ehr.get("/fhir/DiagnosticReport", params={"patient": pid}).status_code == 403
        assert ehr.get(f"/fhir/Patient/{pid}/$everything").status_code == 403
    with closing(reader("system/Observation.s")) as searcher:      # the token's own scopes
        assert searcher.get("/fhir/Observation", params={"patient": pid}).status_code == 200
        refused = searcher.get(f"/fhir/Observation/{first['id']}")
        assert refused.status_code == 403 and "system/Observation.rs" in refused.json()[
            "issue"][0]["diagnostics"]
        assert searcher.get(f"/fhir/Patient/{pid}").status_code == 403
    with closing(reader("system/Observation.r")) as only_read:       # r without s
        assert only_read.get(f"/fhir/Observation/{first['id']}").status_code == 200
        no_search = only_read.get("/fhir/Observation", params={"patient": pid})
        assert no_search.status_code == 403
        assert "the 's' permission" in no_search.json()["issue"][0]["diagnostics"]
