"""Report PDFs are drawn in the report worker processes, never in a request that did not ask for
that one PDF (issue 16 item 3), on a real console with twin sessions and a real SQLite file:

- a session that ends has its outcome metrics and report drawn and stored with no request;
- ``$everything`` of a patient with 20 sessions answers cold within 1 s, with 100 within 2 s,
  every resource valid (fhir.resources R4B), every report referenced, no PDF drawn;
- ``GET …/report.pdf`` of a report not drawn yet draws just that one, in a worker process at
  nice +10 (not the server's), ahead of the queue;
- a worker that dies mid-render is replaced and the job retried; a queued job of a session whose
  end is not committed is retried, then given up naming why.

"Cold": a server that has not served these sessions before and no report PDF drawn; the outcome
metrics are stored, as the report workers store them at each session's end (copied here with
the samples, as ``tests.fhir_population`` does, so 100 sessions cost one run).
"""

from __future__ import annotations

import io
import os
import signal
import time
from contextlib import closing

import pypdf
import pytest
from fhir.resources.R4B import get_fhir_model_class

from app.reports.renderer import ReportRenderer, ReportUnavailable
from tests.api_server import client_for
from tests.fhir_population import _copy_sessions
from tests.report_sessions import new_patient, prescribe, twin_sessions

COLD_LIMIT_S = {20: 1.0, 100: 2.0}           # the must-show


def report_rows(made) -> set[int]:
    db = made.server.storage.connect()
    try:
        return {r[0] for r in db.execute("SELECT session_id FROM session_reports")}
    finally:
        db.close()


def wait_for(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if value := predicate():
            return value
        time.sleep(0.1)
    pytest.fail(f"{what} did not happen in {timeout_s} s")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    made = twin_sessions(tmp_path_factory.mktemp("reports-off"), runs=1)
    yield made
    made.server.stop()


@pytest.fixture(scope="module")
def renderer(made):
    return made.server.server.config.app.state.reports


@pytest.fixture(scope="module")
def patients(made, renderer):
    """{sessions: patient id}: patients with 20 and 100 copies of the run session, whose
    outcomes are stored and reports not drawn."""
    template = made.sessions[0]
    wait_for(lambda: template in report_rows(made), 60, "the run session's report")
    made_here = {}
    db = made.server.storage.connect()
    with closing(client_for(made.server, "clinician")) as clinician:
        for count in COLD_LIMIT_S:
            pid = new_patient(clinician, name=f"Cold {count}")
            rx = prescribe(clinician, pid, repetitions=1, duration_s=2)
            with db.conn:
                _copy_sessions(db, [template], patient_id=pid, prescription_id=rx,
                               copies=count)
            made_here[count] = pid
    db.close()
    return made_here


def test_a_session_that_ends_has_its_metrics_and_report_stored_without_a_request(made,
                                                                                  renderer):
    sid = made.sessions[0]
    wait_for(lambda: sid in report_rows(made), 60, f"session {sid}'s report stored")
    db = made.server.storage.connect()
    assert db.execute("SELECT count(*) FROM session_outcomes WHERE session_id = ?",
                      (sid,)).fetchone()[0] == 1
    pdf = bytes(db.execute("SELECT pdf FROM session_reports WHERE session_id = ?",
                           (sid,)).fetchone()[0])
    db.close()
    assert renderer.stats["queued"] >= 1 and renderer.stats["urgent"] == 0
    assert len(pypdf.PdfReader(io.BytesIO(pdf)).pages) == 4
    with closing(client_for(made.server, "viewer")) as viewer:
        assert viewer.get(f"/api/v1/sessions/{sid}/report.pdf").content == pdf


@pytest.mark.parametrize("count", sorted(COLD_LIMIT_S))
def test_everything_answers_cold_in_bounded_time_referencing_every_report(made, renderer,
                                                                          patients, count):
    before, urgent = report_rows(made), renderer.stats["urgent"]
    with closing(client_for(made.server, "fhir_token")) as ehr:
        start = time.perf_counter()
        reply = ehr.get(f"/fhir/Patient/{patients[count]}/$everything")
        elapsed_s = time.perf_counter() - start
    assert reply.status_code == 200
    print(f"$everything cold, {count} sessions: {elapsed_s:.3f} s")
    assert elapsed_s < COLD_LIMIT_S[count], f"{count} sessions: {elapsed_s:.2f} s"
    bundle = reply.json()
    get_fhir_model_class("Bundle").model_validate(bundle)
    for entry in bundle["entry"]:
        get_fhir_model_class(entry["resource"]["resourceType"]).model_validate(entry["resource"])
    reports = [e["resource"] for e in bundle["entry"]
               if e["resource"]["resourceType"] == "DiagnosticReport"]
    assert len(reports) == count
    for report in reports:
        [form] = report["presentedForm"]
        assert "data" not in form and "size" not in form          # not drawn yet
        assert form["url"] == f"{made.server.url}/fhir/Binary/{report['id']}-report"
    assert report_rows(made) == before and renderer.stats["urgent"] == urgent   # none drawn


def test_a_report_not_drawn_yet_is_drawn_alone_in_a_niced_worker_when_asked(made, renderer,
                                                                            patients):
    db = made.server.storage.connect()
    sid = db.execute("SELECT max(id) FROM sessions WHERE patient_id = ?",
                     (patients[20],)).fetchone()[0]
    db.close()
    before, rendered = report_rows(made), renderer.stats["rendered"]
    assert sid not in before
    with closing(client_for(made.server, "fhir_token")) as ehr:
        reply = ehr.get(f"/fhir/Binary/{sid}-report")
        assert reply.status_code == 200 and reply.headers["content-type"] == "application/pdf"
        assert len(pypdf.PdfReader(io.BytesIO(reply.content)).pages) >= 4   # progress: 20 rows
        form = ehr.get(f"/fhir/DiagnosticReport/{sid}").json()["presentedForm"][0]
    assert report_rows(made) == before | {sid}                     # that one, and only it
    assert renderer.stats["rendered"] == rendered + 1
    assert form["size"] == len(reply.content)
    [worker] = renderer.worker_pids()                 # a process of its own, behind the server
    assert worker != os.getpid()
    assert os.getpriority(os.PRIO_PROCESS, worker) == os.getpriority(os.PRIO_PROCESS, 0) + 10


def test_a_worker_that_dies_mid_render_is_replaced_and_the_job_retried(made, patients):
    db = made.server.storage.connect()
    sid = db.execute("SELECT min(id) FROM sessions WHERE patient_id = ?",
                     (patients[100],)).fetchone()[0]
    db.close()
    own = ReportRenderer(made.server.settings.db_path, attempts=2, retry_delay_s=0.1)
    try:
        future = own.render(sid)
        [first] = wait_for(own.worker_pids, 30, "the worker's start")
        os.kill(first, signal.SIGKILL)                 # while it loads or draws the report
        pdf = future.result(120)
        assert own.worker_pids() and first not in own.worker_pids()
    finally:
        own.close()
    assert own.stats["retried"] == 1 and own.stats["rendered"] == 1
    assert len(pypdf.PdfReader(io.BytesIO(pdf)).pages) == 4


def test_a_queued_session_not_finished_is_retried_then_given_up_naming_why(made, patients):
    db = made.server.storage.connect()
    sid = db.execute("SELECT min(id) FROM sessions WHERE patient_id = ?",
                     (patients[20],)).fetchone()[0]
    with db.conn:
        db.execute("UPDATE sessions SET status = 'running' WHERE id = ?", (sid,))
    own = ReportRenderer(made.server.settings.db_path, attempts=2, retry_delay_s=0.1)
    try:
        with pytest.raises(ReportUnavailable, match=f"session {sid} is running, not finished"):
            own.queue(sid).result(120)
        assert own.stats["retried"] == 1 and own.stats["failed"] == 1
        with db.conn:
            db.execute("UPDATE sessions SET status = 'completed' WHERE id = ?", (sid,))
        assert own.queue(sid).result(120)[:5] == b"%PDF-"
    finally:
        own.close()
        db.close()
    assert sid in report_rows(made)
