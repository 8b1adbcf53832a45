"""The session report end to end: real sessions on the twin, the PDF over the real server (its
pages and text, extracted with pypdf), reproducible from stored data, the metrics exports and
``rehab report``."""

import csv
import io
import json

import pypdf
import pytest

from app.cli import main
from app.reports import load_record, make_report
from app.storage import Storage
from tests.api_server import client_for
from tests.report_sessions import module_client, module_console

made = module_console("reports", runs=2)
viewer = module_client("viewer")


def _pages(pdf: bytes) -> list[str]:
    return [page.extract_text() for page in pypdf.PdfReader(io.BytesIO(pdf)).pages]


def test_the_report_has_its_four_pages_and_their_text(made, viewer):
    sid = made.sessions[-1]
    reply = viewer.get(f"/api/v1/sessions/{sid}/report.pdf")
    assert reply.status_code == 200 and reply.headers["content-type"] == "application/pdf"
    pages = _pages(reply.content)
    assert len(pages) == 4
    first, curves, metrics, progress = pages
    patient = viewer.get(f"/api/v1/patients/{made.patient_id}").json()
    for text in ("Session report", patient["name"], patient["mrn"], "elbow_flexion",
                 "ROM snapshot", "Twin dry run", "completed", "user:clinician", "Prescribed by"):
        assert text in first
    assert "Commanded vs measured" in curves and "Hand speed" in curves
    for text in ("Metrics per joint", "SPARC", "LDLJ", "Path length ratio", "Safety events"):
        assert text in metrics
    assert "Progress across the patient's sessions" in progress
    rows = [line.split() for line in progress.splitlines() if line[:1].isdigit()]
    assert [int(r[0]) for r in rows] == made.sessions          # both sessions, in order
    assert "Page 4/4" in progress


def test_the_report_is_made_again_bit_for_bit_from_the_stored_data(made, viewer):
    sid = made.sessions[0]
    served = viewer.get(f"/api/v1/sessions/{sid}/report.pdf").content
    assert viewer.get(f"/api/v1/sessions/{sid}/report.pdf").content == served
    db = Storage(made.server.settings.db_path).connect()
    remade = make_report(db, load_record(db, sid))
    db.close()
    assert remade == served
    metrics = viewer.get(f"/api/v1/sessions/{sid}/metrics").json()["metrics"]
    sparc = f"{metrics['hand']['sparc']:.3f}"
    assert sparc in _pages(served)[2]                           # the table shows the metrics


def test_a_corrected_patient_record_gives_a_new_report(made):
    clinician = client_for(made.server, "clinician")
    sid = made.sessions[0]
    before = clinician.get(f"/api/v1/sessions/{sid}/report.pdf").content
    assert clinician.patch(f"/api/v1/patients/{made.patient_id}",
                           json={"name": "Corrected Name"}).status_code == 200
    after = clinician.get(f"/api/v1/sessions/{sid}/report.pdf").content
    clinician.close()
    assert after != before and "Corrected Name" in _pages(after)[0]


def test_metrics_export_as_json_and_as_csv(made, viewer):
    sid = made.sessions[0]
    document = viewer.get(f"/api/v1/sessions/{sid}/metrics").json()
    assert document["session_id"] == sid
    metrics = document["metrics"]
    assert metrics["rom"]["elbow_flexion"]["of_commanded_pct"] > 95
    assert metrics["tracking"]["rms_deg"] < 1.0 and metrics["hand"]["movements"] >= 1
    for request in ({"params": {"format": "csv"}}, {"headers": {"Accept": "text/csv"}}):
        reply = viewer.get(f"/api/v1/sessions/{sid}/metrics", **request)
        assert reply.headers["content-type"].startswith("text/csv")
        rows = {r["metric"]: r for r in csv.DictReader(io.StringIO(reply.text))}
        assert float(rows["hand.sparc"]["value"]) == pytest.approx(metrics["hand"]["sparc"])
        assert rows["tracking.rms_deg"]["unit"] == "deg"


def test_rehab_report_writes_the_pdf_the_metrics_and_the_export(made, tmp_path, capsys):
    sid, db = made.sessions[0], str(made.server.settings.db_path)
    assert main(["report", str(sid), "--out", str(tmp_path / "r.pdf"), "--db", db]) == 0
    assert len(_pages((tmp_path / "r.pdf").read_bytes())) == 4
    assert main(["report", str(sid), "--out", str(tmp_path / "m.csv"), "--db", db]) == 0
    assert (tmp_path / "m.csv").read_text().startswith("session_id,metric,value,unit")
    assert main(["report", str(sid), "--out", str(tmp_path / "all.json"), "--db", db,
                 "--json"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["format"] == "json" and printed["session_id"] == sid
    export = json.loads((tmp_path / "all.json").read_text())
    assert len(export["samples"]["t_s"]) == export["metrics"]["samples"] > 100
    assert len(export["samples"]["q_deg"][0]) == 6


def test_rehab_report_writes_the_samples_as_the_api_serves_them(made, viewer, tmp_path):
    sid, db = made.sessions[0], str(made.server.settings.db_path)
    for fmt in ("csv", "json", "parquet"):
        out = tmp_path / f"samples.{fmt}"
        args = ["report", str(sid), "--samples", "--out", str(out), "--db", db,
                "--start-s", "1", "--every-n", "3"]
        assert main(args) == 0
        served = viewer.get(f"/api/v1/sessions/{sid}/samples",
                            params={"format": fmt, "start_s": 1, "every_n": 3})
        assert served.status_code == 200 and out.read_bytes() == served.content, fmt
    assert main(["report", str(sid), "--samples", "--every-n", "0", "--out",
                 str(tmp_path / "x.csv"), "--db", db]) == 2


def test_bad_requests_name_what_is_wrong(made, viewer, tmp_path, capsys):
    reply = viewer.get(f"/api/v1/sessions/{made.sessions[0]}/metrics", params={"format": "xml"})
    assert reply.status_code == 422 and reply.json()["field"] == "format"
    assert viewer.get("/api/v1/sessions/999999/report.pdf").status_code == 404
    assert viewer.get("/api/v1/sessions/0/metrics").status_code == 422
    db = str(made.server.settings.db_path)
    assert main(["report", "1", "--out", str(tmp_path / "r.txt"), "--db", db]) == 2
    assert main(["report", "999999", "--out", str(tmp_path / "r.pdf"), "--db", db]) == 2
    assert "no session 999999" in capsys.readouterr().err
