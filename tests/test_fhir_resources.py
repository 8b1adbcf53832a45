"""The FHIR facade over the real server with real twin sessions: every resource validates with
fhir.resources (R4B), Observations carry the right codes, units and patient references,
searches filter by patient, date and code, errors are OperationOutcomes, scopes are enforced."""

import base64
import io
from contextlib import closing

import pypdf
import pytest
from fhir.resources.R4B import get_fhir_model_class

from tests.api_server import client_for
from tests.report_sessions import module_client, module_console

FHIR_JSON = "application/fhir+json"
METRIC = "urn:rehab-console:metric"


def valid(resource: dict) -> dict:
    get_fhir_model_class(resource["resourceType"]).model_validate(resource)
    return resource


made = module_console("fhir", runs=2)
ehr = module_client("fhir_token")


@pytest.fixture(scope="module")
def everything(made, ehr):
    reply = ehr.get(f"/fhir/Patient/{made.patient_id}/$everything")
    assert reply.status_code == 200 and reply.headers["content-type"] == FHIR_JSON
    return valid(reply.json())


def _of(bundle: dict, resource_type: str) -> list[dict]:
    return [e["resource"] for e in bundle["entry"] if e["resource"]["resourceType"] == resource_type]


def test_everything_is_a_bundle_of_valid_resources_of_every_kind(made, everything):
    kinds = {e["resource"]["resourceType"] for e in everything["entry"]}
    assert kinds == {"Patient", "Practitioner", "Device", "ServiceRequest", "Procedure",
                     "Observation", "DiagnosticReport"}
    for entry in everything["entry"]:
        valid(entry["resource"])
        assert entry["fullUrl"].endswith(f"/fhir/{entry['resource']['resourceType']}/"
                                         f"{entry['resource']['id']}")
    assert [p["id"] for p in _of(everything, "Procedure")] == [str(s) for s in made.sessions]
    assert _of(everything, "Device")[0]["id"] == "exo6-twin"
    assert everything["total"] == len(everything["entry"])


def test_range_of_motion_observations_have_snomed_body_site_laterality_and_degrees(made,
                                                                                    everything):
    [rom] = [o for o in _of(everything, "Observation")
             if o["id"] == f"{made.sessions[0]}-rom-elbow-flexion"]
    codings = {(c["system"], c["code"]) for c in rom["code"]["coding"]}
    assert ("http://snomed.info/sct", "364564000") in codings
    assert rom["bodySite"]["coding"][0]["code"] == "16953009"
    laterality = rom["bodySite"]["extension"][0]
    assert laterality["url"].endswith("observation-structureLaterality")
    assert laterality["valueCodeableConcept"]["coding"][0]["code"] == "24028007"   # right
    low, high = rom["valueRange"]["low"], rom["valueRange"]["high"]
    assert low["system"] == "http://unitsofmeasure.org" and low["code"] == high["code"] == "deg"
    assert 5 < low["value"] < 20 and 80 < high["value"] < 95
    assert rom["subject"]["reference"] == f"Patient/{made.patient_id}"
    assert rom["partOf"][0]["reference"] == f"Procedure/{made.sessions[0]}"


def test_metric_observations_have_local_codes_ucum_units_and_the_stored_values(made, ehr,
                                                                               everything):
    sid = made.sessions[0]
    metrics = client_for(made.server, "viewer").get(
        f"/api/v1/sessions/{sid}/metrics").json()["metrics"]
    by_id = {o["id"]: o for o in _of(everything, "Observation")}
    sparc, rms = by_id[f"{sid}-sparc"], by_id[f"{sid}-tracking-error-rms"]
    assert sparc["code"]["coding"][0] == {"system": METRIC, "code": "sparc",
                                          "display": sparc["code"]["coding"][0]["display"]}
    assert sparc["valueQuantity"]["code"] == "1"
    assert sparc["valueQuantity"]["value"] == pytest.approx(metrics["hand"]["sparc"])
    assert rms["valueQuantity"] == {"value": pytest.approx(metrics["tracking"]["rms_deg"]),
                                    "unit": "deg", "system": "http://unitsofmeasure.org",
                                    "code": "deg"}
    assert len(rms["component"]) == 6
    assert by_id[f"{sid}-peak-speed"]["valueQuantity"]["code"] == "m/s"
    assert by_id[f"{sid}-interaction-torque-peak"]["valueQuantity"]["code"] == "N.m"
    work = by_id[f"{sid}-robot-work"]["valueQuantity"]
    assert work["code"] == "J" and work["value"] == pytest.approx(metrics["work"]["robot_work_j"])
    assert by_id[f"{sid}-interaction-torque-rms"]["valueQuantity"]["code"] == "N.m"
    for observation in by_id.values():
        assert observation["subject"]["reference"] == f"Patient/{made.patient_id}"
        assert observation["status"] == "final"


def test_the_diagnostic_report_references_the_session_pdf_served_as_a_binary(made, ehr):
    sid = made.sessions[-1]
    report = valid(ehr.get(f"/fhir/DiagnosticReport/{sid}").json())
    [form] = report["presentedForm"]
    assert "data" not in form and form["contentType"] == "application/pdf"
    assert form["url"] == f"{made.server.url}/fhir/Binary/{sid}-report"
    raw = ehr.get(form["url"])
    assert raw.status_code == 200 and raw.headers["content-type"] == "application/pdf"
    pdf = raw.content
    assert len(pypdf.PdfReader(io.BytesIO(pdf)).pages) == 4
    assert pdf == client_for(made.server, "viewer").get(
        f"/api/v1/sessions/{sid}/report.pdf").content
    binary = valid(ehr.get(form["url"], headers={"Accept": FHIR_JSON}).json())
    assert binary["resourceType"] == "Binary" and binary["contentType"] == "application/pdf"
    assert base64.b64decode(binary["data"]) == pdf
    stored = valid(ehr.get(f"/fhir/DiagnosticReport/{sid}").json())["presentedForm"][0]
    assert stored["size"] == len(pdf)                   # once stored, its size is known
    assert {r["reference"] for r in report["result"]} >= {f"Observation/{sid}-sparc"}


def test_a_report_pdf_needs_read_access_to_diagnostic_reports(made):
    url = f"/fhir/Binary/{made.sessions[0]}-report"
    assert client_for(made.server, "anonymous").get(url).status_code == 401
    refused = client_for(made.server, "read_token").get(url)
    assert refused.status_code == 403
    assert "system/DiagnosticReport.rs" in valid(refused.json())["issue"][0]["diagnostics"]


@pytest.mark.parametrize("rid, status, words", [
    ("999999-report", 404, "Binary/{session id}-report"), ("1-pdf", 404, "-report"),
    ("x", 404, "-report")])
def test_a_binary_that_is_no_report_is_an_operation_outcome(ehr, rid, status, words):
    reply = ehr.get(f"/fhir/Binary/{rid}")
    assert reply.status_code == status
    outcome = valid(reply.json())
    assert outcome["resourceType"] == "OperationOutcome"
    assert words in outcome["issue"][0]["diagnostics"]


def test_searches_filter_by_patient_date_and_code(made, ehr):
    pid = made.patient_id

    def search(resource_type, **params):
        reply = ehr.get(f"/fhir/{resource_type}", params={"patient": pid, **params})
        assert reply.status_code == 200 and reply.headers["content-type"] == FHIR_JSON
        bundle = valid(reply.json())
        assert bundle["type"] == "searchset"
        return [e["resource"] for e in bundle.get("entry", [])]

    rom = search("Observation", code="http://snomed.info/sct|364564000")
    assert [o["id"] for o in rom] == [f"{s}-rom-elbow-flexion" for s in made.sessions]
    assert len(search("Observation", code=f"{METRIC}|sparc,{METRIC}|ldlj")) == 4
    assert len(search("Observation", code="sparc", date="ge2000-01-01")) == 2
    assert search("Observation", date="lt2000") == []
    day = rom[0]["effectivePeriod"]["start"][:10]
    assert len(search("Observation", code="364564000", date=day)) == 2
    assert len(search("Procedure")) == 2 and len(search("DiagnosticReport")) == 2
    assert len(search("Procedure", patient=f"Patient/{pid}")) == 2
    assert ehr.get("/fhir/Observation", params={"patient": 999999}).json()["total"] == 0


@pytest.mark.parametrize("path, params, status, words", [
    ("/fhir/Observation", {"patient": "1", "colour": "red"}, 400, "unknown parameter 'colour'"),
    ("/fhir/Observation", {"patient": "1", "date": "2026-13-01"}, 400, "calendar date"),
    ("/fhir/Observation", {"patient": "1", "date": "ap2026"}, 400, "ap is not supported"),
    ("/fhir/Observation", {"patient": ["1", "2"]}, 400, "at most one patient"),
    ("/fhir/Observation", {"_count": "-1"}, 400, "_count: got '-1'"),
    ("/fhir/Observation", {"_summary": "true"}, 400, "allowed: count"),
    ("/fhir/Observation", {"patient": "Group/1"}, 400, "a patient id"),
    ("/fhir/Patient/999999", {}, 404, "no Patient/999999"),
    ("/fhir/Patient/not_an_id", {}, 404, "FHIR ids"),
    ("/fhir/Medication/1", {}, 404, "not served"),
    ("/fhir/Device/exo9", {}, 404, "exo6-twin"),
    ("/fhir/Patient/999999/$everything", {}, 404, "no patient"),
])
def test_errors_are_operation_outcomes_that_say_what_is_allowed(ehr, path, params, status,
                                                                 words):
    reply = ehr.get(path, params=params)
    assert reply.status_code == status and reply.headers["content-type"] == FHIR_JSON
    outcome = valid(reply.json())
    assert outcome["resourceType"] == "OperationOutcome" and words in outcome["issue"][0][
        "diagnostics"]


def test_fhir_needs_the_fhir_scope_per_resource_type(made):
    for principal in ("read_token", "write_token"):
        reply = client_for(made.server, principal).get(
            "/fhir/Observation", params={"patient": made.patient_id})
        assert reply.status_code == 403
        issue = valid(reply.json())["issue"][0]
        assert issue["code"] == "forbidden" and "system/Observation.rs" in issue["diagnostics"]
    anonymous = client_for(made.server, "anonymous")
    assert anonymous.get("/fhir/metadata").status_code == 200          # public (CONTRACT.md)
    refused = anonymous.get("/fhir/Observation")
    assert refused.status_code == 401 and valid(refused.json())["issue"][0]["code"] == "login"
    assert client_for(made.server, "viewer").get(
        f"/fhir/Patient/{made.patient_id}").status_code == 200


# Every route under /fhir, and what of the CapabilityStatement stands for it. The status and
# file URLs of a Bulk export are handed out by the kick-off and its manifest (Bulk Data IG), and
# the SMART discovery document and token endpoint by the security section, not as resources.
FHIR_ROUTES = {
    ("GET", "/fhir/metadata"): "the statement itself",
    ("GET", "/fhir/.well-known/smart-configuration"): "security: SMART-on-FHIR",
    ("POST", "/fhir/token"): "security: oauth-uris token",
    ("GET", "/fhir/$export"): "rest.operation export",
    ("GET", "/fhir/Patient/$export"): "Patient operation export",
    ("GET", "/fhir/$export-status/{job_id}"): "export: Content-Location",
    ("DELETE", "/fhir/$export-status/{job_id}"): "export: Content-Location",
    ("GET", "/fhir/bulk-files/{job_id}/{name}"): "export: manifest output url",
    ("GET", "/fhir/Patient/{pid}/$everything"): "Patient operation everything",
    ("GET", "/fhir/{resource_type}"): "search-type of the searchable types",
    ("GET", "/fhir/Binary/{rid}"): "Binary read",
    ("GET", "/fhir/{resource_type}/{rid}"): "read of the readable types",
}
VALUES = {"reference": None, "date": "ge2000-01-01", "token": "http://snomed.info/sct|364564000"}


def _fhir_routes(made) -> set[tuple[str, str]]:
    """The server's routes under /fhir, from its OpenAPI document (every route is in it)."""
    with closing(client_for(made.server, "read_token")) as reader:
        paths = reader.get("/openapi.json").json()["paths"]
    return {(method.upper(), path) for path, operations in paths.items()
            if path.startswith("/fhir") for method in operations}


def test_the_capability_statement_advertises_exactly_what_is_served(made, ehr):
    statement = valid(ehr.get("/fhir/metadata").json())
    assert statement["fhirVersion"] == "4.0.1" and statement["format"] == [FHIR_JSON]
    assert _fhir_routes(made) == set(FHIR_ROUTES)       # a new route must be advertised here
    rest = statement["rest"][0]
    resources = {r["type"]: r for r in rest["resource"]}
    assert set(resources) == {"Patient", "Practitioner", "Device", "ServiceRequest",
                              "Procedure", "Observation", "DiagnosticReport", "Binary"}
    every_param = {p["name"] for r in resources.values() for p in r.get("searchParam", [])}
    assert every_param == {"patient", "date", "code", "_lastUpdated"}
    for resource_type, entry in resources.items():
        interactions = {i["code"] for i in entry["interaction"]}
        assert interactions <= {"read", "search-type"}
        missing = "999999-report" if resource_type == "Binary" else "999999"
        read = ehr.get(f"/fhir/{resource_type}/{missing}")        # advertised: served
        assert "read" in interactions and read.status_code == 404
        assert "not served" not in valid(read.json())["issue"][0]["diagnostics"]
        search = ehr.get(f"/fhir/{resource_type}", params={"_count": 1})
        if "search-type" not in interactions:                    # not advertised: refused
            assert "searchParam" not in entry and search.status_code in (404, 405)
            assert valid(search.json())["issue"][0]["code"] == "not-supported"
            continue
        assert search.status_code == 200
        advertised = {p["name"]: p["type"] for p in entry["searchParam"]}
        for name, kind in advertised.items():
            value = made.patient_id if kind == "reference" else VALUES[kind]
            answer = ehr.get(f"/fhir/{resource_type}", params={name: value, "_count": 1})
            assert answer.status_code == 200, (resource_type, name, answer.text)
        assert ehr.get(f"/fhir/{resource_type}", params={"_summary": "count"}).status_code \
            == 200
        for name in every_param - set(advertised) | {"name", "_sort"}:
            refused = ehr.get(f"/fhir/{resource_type}", params={name: "x"})
            assert refused.status_code == 400 and f"unknown parameter {name!r}" in valid(
                refused.json())["issue"][0]["diagnostics"]
    for resource_type in ("Medication", "Group", "Encounter"):  # not advertised: not served
        assert ehr.get(f"/fhir/{resource_type}/1").status_code == 404
        assert ehr.get(f"/fhir/{resource_type}").status_code == 404
    # operations: the advertised ones answer, Group export (no groups) is not served
    assert [o["name"] for o in resources["Patient"]["operation"]] == ["everything", "export"]
    assert [o["name"] for o in rest["operation"]] == ["export"]
    assert ehr.get(f"/fhir/Patient/{made.patient_id}/$everything").status_code == 200
    for path in ("/fhir/$export", "/fhir/Patient/$export"):
        kick_off = ehr.get(path, params={"_type": "Patient"},
                           headers={"Prefer": "respond-async"})
        assert kick_off.status_code == 202, kick_off.text
        assert ehr.delete(kick_off.headers["content-location"]).status_code == 202
    assert ehr.get("/fhir/Group/1/$export", headers={"Prefer": "respond-async"}
                   ).status_code == 404
    security = rest["security"]
    assert security["service"][0]["coding"][0]["code"] == "SMART-on-FHIR"
    assert security["extension"][0]["extension"][0]["valueUri"] == f"{made.server.url}/fhir/token"
    assert "system/Observation.rs" in security["description"]
    assert ehr.get("/fhir/.well-known/smart-configuration").json()["token_endpoint"] == \
        f"{made.server.url}/fhir/token"


@pytest.mark.parametrize("method, path, status, words", [
    ("GET", "/fhir/no/such/route/here", 404, "listed in /fhir/metadata"),
    ("GET", "/fhir/Group/1/$export", 404, "listed in /fhir/metadata"),
    ("POST", "/fhir/Observation", 405, "allowed: GET"),
    ("PUT", "/fhir/Patient/1", 405, "read-only"),
    ("DELETE", "/fhir/Patient/1", 405, "read-only"),
    ("POST", "/fhir/$export", 405, "allowed: GET"),
    ("GET", "/fhir/token", 404, "not supported"),
])
def test_unrouted_paths_and_methods_are_operation_outcomes_too(ehr, method, path, status,
                                                                words):
    reply = ehr.request(method, path, headers={"Prefer": "respond-async"})
    assert reply.status_code == status and reply.headers["content-type"] == FHIR_JSON
    outcome = valid(reply.json())
    assert outcome["resourceType"] == "OperationOutcome" and words in outcome["issue"][0][
        "diagnostics"], outcome
