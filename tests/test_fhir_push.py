"""Pushing a finished session to a hospital FHIR server: a real local HTTP endpoint (started
here, on a free port) that fails the first attempts; the console retries with back-off and
records what it sent, every attempt and the answer."""

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from fhir.resources.R4B import get_fhir_model_class
from pydantic import ValidationError

from app.api.settings import Settings
from app.cli import main

from app.storage import Storage
from tests.api_server import client_for
from tests.report_sessions import twin_sessions
from tests.storage_fixtures import new_session


class FhirEndpoint:
    """A FHIR server stand-in: answers POSTs with the next status of ``script`` (then 200 with
    a transaction-response Bundle), and keeps every body it received."""

    def __init__(self):
        self.script: list[int] = []
        self.received: list[dict] = []
        endpoint = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):
                body = self.rfile.read(int(self.headers["Content-Length"]))
                endpoint.received.append({"path": self.path, "type": self.headers["Content-Type"],
                                          "bundle": json.loads(body)})
                status = endpoint.script.pop(0) if endpoint.script else 200
                reply = {"resourceType": "Bundle", "type": "transaction-response"} \
                    if status == 200 else {"resourceType": "OperationOutcome", "issue": [
                        {"severity": "error", "code": "transient", "diagnostics": "busy"}]}
                data = json.dumps(reply).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/fhir+json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args):
                pass

        self.http = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.http.server_address[1]}/fhir"
        threading.Thread(target=self.http.serve_forever, daemon=True).start()

    def close(self):
        self.http.shutdown()
        self.http.server_close()


@pytest.fixture(scope="module")
def endpoint():
    server = FhirEndpoint()
    yield server
    server.close()


@pytest.fixture(scope="module")
def made(tmp_path_factory, endpoint):
    sessions = twin_sessions(tmp_path_factory.mktemp("push"), runs=1, fhir_push_url=endpoint.url,
                             fhir_push_attempts=4, fhir_push_backoff_s=0.05)
    yield sessions
    sessions.server.stop()


@pytest.fixture
def clinician(made):
    client = client_for(made.server, "clinician")
    yield client
    client.close()


def test_a_push_retries_after_failures_and_records_what_was_sent(made, endpoint, clinician):
    endpoint.script[:] = [503, 502]
    endpoint.received.clear()
    sid = made.sessions[0]
    reply = clinician.post(f"/api/v1/sessions/{sid}/fhir-push")
    assert reply.status_code == 201, reply.text
    record = reply.json()
    assert record["status"] == "delivered" and record["response_status"] == 200
    assert [a["status"] for a in record["attempts"]] == [503, 502, 200]
    assert [a.get("wait_s") for a in record["attempts"]] == [0.05, 0.1, None]    # back-off
    assert len(endpoint.received) == 3 and endpoint.received[0]["path"] == "/fhir"
    assert endpoint.received[0]["type"] == "application/fhir+json"
    bundle = endpoint.received[-1]["bundle"]
    get_fhir_model_class("Bundle").model_validate(bundle)
    assert bundle["type"] == "transaction"
    kinds = [e["resource"]["resourceType"] for e in bundle["entry"]]
    assert {"Patient", "ServiceRequest", "Procedure", "Observation", "DiagnosticReport",
            "Practitioner", "Device"} == set(kinds)
    urls = {e["fullUrl"] for e in bundle["entry"]}
    references = {v for e in bundle["entry"] for v in _references(e["resource"])}
    assert references and references <= urls                    # all point inside the bundle
    procedure = next(e for e in bundle["entry"] if e["resource"]["resourceType"] == "Procedure")
    assert procedure["request"] == {"method": "PUT", "url": "Procedure?identifier="
                                    f"urn:rehab-console:session|{sid}"}
    stored = Storage(made.server.settings.db_path).connect().execute(
        "SELECT bundle FROM fhir_pushes WHERE id = ?", (record["id"],)).fetchone()[0]
    assert json.loads(stored) == bundle                         # the record holds what was sent
    listed = clinician.get(f"/api/v1/sessions/{sid}/fhir-pushes").json()["pushes"]
    assert listed[0]["id"] == record["id"] and listed[0]["status"] == "delivered"


def _references(value):
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "reference":
                yield item
            else:
                yield from _references(item)
    elif isinstance(value, list):
        for item in value:
            yield from _references(item)


def test_a_refused_push_is_not_retried_and_a_failing_server_is_given_up(made, endpoint,
                                                                        clinician):
    sid = made.sessions[0]
    endpoint.script[:] = [400]
    refused = clinician.post(f"/api/v1/sessions/{sid}/fhir-push").json()
    assert refused["status"] == "failed" and [a["status"] for a in refused["attempts"]] == [400]
    assert "OperationOutcome" in refused["response_body"]
    endpoint.script[:] = [503] * 10
    gave_up = clinician.post(f"/api/v1/sessions/{sid}/fhir-push").json()
    endpoint.script.clear()
    assert gave_up["status"] == "failed" and len(gave_up["attempts"]) == 4
    db = Storage(made.server.settings.db_path).connect()
    with pytest.raises(Exception, match="never"):
        db.execute("DELETE FROM fhir_pushes WHERE id = ?", (gave_up["id"],))


def test_only_a_finished_session_is_pushed_and_only_by_a_writer(made, clinician):
    db = Storage(made.server.settings.db_path).connect()
    pending = new_session(db, mrn="PUSH-PENDING")
    db.commit()
    reply = clinician.post(f"/api/v1/sessions/{pending['id']}/fhir-push")
    assert reply.status_code == 422 and "finished session" in reply.json()["allowed"]
    assert client_for(made.server, "viewer").post(
        f"/api/v1/sessions/{made.sessions[0]}/fhir-push").status_code == 403


def test_without_a_configured_server_the_push_says_what_to_set(api_server, api):
    db = api_server.storage.connect()
    session = new_session(db, mrn="PUSH-NO-URL")
    db.commit()
    reply = api["clinician"].post(f"/api/v1/sessions/{session['id']}/fhir-push")
    assert reply.status_code == 422 and reply.json()["field"] == "fhir_push_url"


def test_a_console_set_to_push_on_finish_pushes_each_session_as_it_ends(tmp_path):
    hospital = FhirEndpoint()
    hospital.script[:] = [503]                          # busy once: retried
    made = twin_sessions(tmp_path, runs=1, fhir_push_url=hospital.url,
                         fhir_push_on_finish=True, fhir_push_backoff_s=0.05)
    try:
        sid = made.sessions[0]
        clinician = client_for(made.server, "clinician")
        deadline = time.monotonic() + 60
        while not (pushes := clinician.get(f"/api/v1/sessions/{sid}/fhir-pushes").json()
                   ["pushes"]) and time.monotonic() < deadline:
            time.sleep(0.1)
        clinician.close()
        assert len(pushes) == 1, "nothing was pushed when the session finished"
        record = pushes[0]
        assert record["status"] == "delivered" and record["created_by"] == "console (on finish)"
        assert [a["status"] for a in record["attempts"]] == [503, 200]
        procedures = [e["resource"] for e in hospital.received[-1]["bundle"]["entry"]
                      if e["resource"]["resourceType"] == "Procedure"]
        assert [p["identifier"][0]["value"] for p in procedures] == [str(sid)]
        db = Storage(made.server.settings.db_path).connect()
        row = db.execute("SELECT principal_kind, principal_name, method FROM audit_log WHERE "
                         "action = 'session.fhir_push'").fetchall()
        assert row == [("system", "console", "AUTO")]
    finally:
        made.server.stop()
        hospital.close()


def test_push_on_finish_needs_a_fhir_server(tmp_path, capsys):
    with pytest.raises(ValidationError, match="fhir_push_on_finish needs fhir_push_url"):
        Settings(db_path=tmp_path / "c.db", fhir_push_on_finish=True)
    assert main(["serve", "--fhir-push-on-finish", "--db", str(tmp_path / "c.db")]) == 2
    assert "--fhir-push-on-finish" in capsys.readouterr().err
    assert main(["serve", "--fhir-push-url", "ftp://hospital/fhir"]) == 2
    assert "http:// or https://" in capsys.readouterr().err
