"""Bulk Data export of a population of 20 patients with 59 sessions through the real server:
kick-off, polling with progress, the manifest, NDJSON files whose every line validates as an R4
resource (fhir.resources R4B) and whose counts equal the database's; _type and _since; the
same authorisation for the files; files deleted after expiry."""

import json
import os
import time
from contextlib import closing
from pathlib import Path

import httpx
import pytest
from fhir.resources.R4B import get_fhir_model_class

from app.storage import fhir_exports as export_store
from tests.api_server import client_for

ASYNC = {"Prefer": "respond-async", "Accept": "application/fhir+json"}
SNOMED = "http://snomed.info/sct"
LATERALITY = {"right": "24028007", "left": "7771000"}
SITES = {"rom": {"16982005", "16953009", "14975008", "74670003"}, "hand": {"85562004"},
         "upper limb": {"53120007"}}
HAND_METRICS = {"sparc", "ldlj", "velocity-peaks", "path-length-ratio", "movement-time",
                "peak-speed", "mean-speed"}


def export(client: httpx.Client, path: str = "/fhir/$export", *, timeout_s: float = 90,
           **params) -> tuple[dict, list[str]]:
    """Kick off, poll every 20 ms to the end: (manifest, the X-Progress values seen)."""
    kick_off = client.get(path, params=params, headers=ASYNC)
    assert kick_off.status_code == 202, kick_off.text
    status_url = kick_off.headers["content-location"]
    progress, deadline = [], time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        reply = client.get(status_url)
        if reply.status_code == 200:
            return reply.json() | {"_status_url": status_url}, progress
        assert reply.status_code == 202, reply.text
        progress.append(reply.headers["x-progress"])
        time.sleep(0.02)
    pytest.fail(f"the export did not finish in {timeout_s} s; progress {progress[-3:]}")


def lines(client: httpx.Client, url: str) -> list[dict]:
    reply = client.get(url)
    assert reply.status_code == 200 and reply.headers["content-type"] == "application/fhir+ndjson"
    return [json.loads(line) for line in reply.text.splitlines()]


def database_counts(server) -> dict[str, int]:
    """What the database holds, counted from its tables and stored outcome metrics."""
    db = server.storage.connect()
    count = lambda sql: db.execute(sql).fetchone()[0]  # noqa: E731
    observations = 0
    for (metrics,) in db.execute("SELECT o.metrics FROM session_outcomes o JOIN sessions s ON "
                                 "s.id = o.session_id").fetchall():
        metrics = json.loads(metrics)
        moved = [j for j in metrics["joints"] if metrics["rom"][j]["commanded_deg"][0] is not None
                 and metrics["rom"][j]["commanded_deg"][1] - metrics["rom"][j]["commanded_deg"][0]
                 >= 0.5]
        observations += len(moved) + 12   # + tracking rms/max, 7 hand metrics, peak torque,
        #                                   robot work, interaction torque RMS
    counts = {"Patient": count("SELECT count(*) FROM patients"),
              "ServiceRequest": count("SELECT count(*) FROM prescriptions"),
              "Procedure": count("SELECT count(*) FROM sessions"),
              "DiagnosticReport": count("SELECT count(*) FROM sessions WHERE status IN "
                                        "('completed', 'stopped', 'aborted', 'interrupted')"),
              "Observation": observations}
    db.close()
    return counts


@pytest.fixture(scope="module")
def ehr(population):
    with closing(client_for(population.server, "fhir_token")) as client:
        yield client


@pytest.fixture(scope="module")
def full_export(ehr):
    return export(ehr)


def test_a_system_export_has_a_manifest_of_ndjson_files_with_the_database_counts(
        population, ehr, full_export):
    manifest, progress = full_export
    assert manifest["requiresAccessToken"] is True and manifest["error"] == []
    assert manifest["request"].endswith("/fhir/$export") and manifest["transactionTime"]
    job_id = manifest["_status_url"].rsplit("/", 1)[1]
    db = population.server.storage.connect()
    assert export_store.get_export(db, job_id)["progress"] == "done"
    db.close()
    # Progress is stored after each patient; polled every 20 ms, the export (no PDF to draw)
    # shows some of its steps: "starting" until the spawned process has done a patient, then
    # "k/20 patients", k rising.
    assert all(p == "starting" or p.endswith(f"/{len(population.patients)} patients")
               for p in progress)
    done = [int(p.split("/")[0]) for p in progress if p != "starting"]
    assert done and done == sorted(done) and 0 < done[-1] <= len(population.patients), progress
    by_type = {o["type"]: o for o in manifest["output"]}
    assert set(by_type) == {"Patient", "ServiceRequest", "Procedure", "Observation",
                            "DiagnosticReport", "Practitioner", "Device"}
    expected = database_counts(population.server)
    assert expected["Patient"] == 20 and expected["Procedure"] == 59
    for resource_type, count in expected.items():
        assert by_type[resource_type]["count"] == count, resource_type
    for resource_type, output in by_type.items():
        resources = lines(ehr, output["url"])
        assert len(resources) == output["count"]
        model = get_fhir_model_class(resource_type)
        for resource in resources:
            assert resource["resourceType"] == resource_type
            model.model_validate(resource)


def test_every_observation_body_site_is_snomed_with_laterality_and_sex_is_gender(
        population, ehr, full_export):
    by_type = {o["type"]: o["url"] for o in full_export[0]["output"]}
    patients = {p["id"]: p for p in lines(ehr, by_type["Patient"])}
    for pid, sex in population.sex.items():
        assert patients[str(pid)].get("gender") == sex
    observations = lines(ehr, by_type["Observation"])
    assert {population.side[int(o["subject"]["reference"].split("/")[1])]
            for o in observations} == {"left", "right"}
    sites = set()
    for observation in observations:
        pid = int(observation["subject"]["reference"].split("/")[1])
        side = population.side[pid]
        site = observation["bodySite"]
        structure, lateral = site["coding"][0], site["coding"][1]
        assert structure["system"] == lateral["system"] == SNOMED
        assert lateral["code"] == f"{structure['code']}:272741003={LATERALITY[side]}"
        laterality = site["extension"][0]
        assert laterality["url"].endswith("/observation-structureLaterality")
        assert laterality["valueCodeableConcept"]["coding"][0] == {
            "system": SNOMED, "code": LATERALITY[side], "display": side.capitalize()}
        rom = any(c["code"] == "364564000" for c in observation["code"]["coding"])
        metric = observation["code"]["coding"][-1]["code"]
        expected = SITES["rom"] if rom else SITES["hand"] if metric in HAND_METRICS \
            else SITES["upper limb"]
        assert structure["code"] in expected, (observation["id"], structure)
        sites.add(structure["code"])
        assert observation["category"][0]["coding"][0]["code"] == ("exam" if rom else
                                                                   "activity")
        kind = "passive" if population.mode[pid] == "passive" else "active"
        assert observation["method"]["coding"][0]["code"] == f"robot-measured-{kind}"
        value_range = observation.get("valueRange", {})
        for quantity in [observation.get("valueQuantity"), value_range.get("low"),
                         value_range.get("high")] + [
                c.get("valueQuantity") for c in observation.get("component", [])]:
            if quantity:
                assert quantity["system"] == "http://unitsofmeasure.org" and quantity["code"]
    assert sites == {"16953009", "85562004", "53120007"}     # elbow (moved), hand, upper limb
    assert {population.mode[p] for p in population.patients} == {"passive", "assist"}


def test_the_export_references_each_report_pdf_and_draws_none(population, ehr, full_export):
    by_type = {o["type"]: o["url"] for o in full_export[0]["output"]}
    reports = lines(ehr, by_type["DiagnosticReport"])
    base = f"{population.server.url}/fhir"
    for report in reports:
        [form] = report["presentedForm"]
        assert "data" not in form and form["url"] == f"{base}/Binary/{report['id']}-report"
    db = population.server.storage.connect()
    drawn = db.execute("SELECT count(*) FROM session_reports").fetchone()[0]
    db.close()
    assert drawn < len(reports)        # the copied sessions' reports were never drawn
    first = reports[-1]["presentedForm"][0]["url"]
    pdf = ehr.get(first)                # drawn on its first read, by the report workers
    assert pdf.status_code == 200 and pdf.content[:5] == b"%PDF-"


def test_a_patient_level_export_has_the_compartment_with_the_database_counts(population,
                                                                            ehr):
    manifest, _ = export(ehr, "/fhir/Patient/$export")
    assert manifest["request"].endswith("/fhir/Patient/$export")
    by_type = {o["type"]: o["count"] for o in manifest["output"]}
    assert by_type == database_counts(population.server)     # no Practitioner, no Device


def test_the_export_runs_in_a_process_of_its_own_that_ends(population, ehr, full_export):
    job_id = full_export[0]["_status_url"].rsplit("/", 1)[1]
    process = population.server.server.config.app.state.fhir_export_processes[job_id]
    assert process.pid != os.getpid() and process.name.startswith("rehab-fhir-export-")
    process.join(10)
    assert process.exitcode == 0


def test_type_and_since_narrow_a_patient_level_export(population, ehr, full_export):
    manifest, _ = export(ehr, "/fhir/Patient/$export", _type="Patient,Procedure")
    assert {o["type"] for o in manifest["output"]} == {"Patient", "Procedure"}
    db = population.server.storage.connect()
    newest = db.execute("SELECT max(updated_at) FROM patients").fetchone()[0]
    db.close()
    later, _ = export(ehr, "/fhir/Patient/$export", _type="Patient", _since=newest)
    [patients] = later["output"]
    updated = [p for p in lines(ehr, patients["url"])]
    assert [p["meta"]["lastUpdated"] for p in updated] == [newest]


def test_export_files_need_the_same_caller_and_are_deleted_after_expiry(population, ehr,
                                                                        full_export):
    manifest = full_export[0]
    url = manifest["output"][0]["url"]
    with closing(client_for(population.server, "viewer")) as someone_else:
        assert someone_else.get(url).status_code == 404
        assert someone_else.get(manifest["_status_url"]).status_code == 404
    assert httpx.get(url).status_code == 401
    with closing(client_for(population.server, "read_token")) as reader:
        refused = reader.get("/fhir/$export", headers=ASYNC)
        assert refused.status_code == 403 and refused.json()["resourceType"] == \
            "OperationOutcome"
    small, _ = export(ehr, _type="Device")
    job_id = small["_status_url"].rsplit("/", 1)[1]
    folder = Path(population.server.settings.db_path).parent / "fhir-exports" / job_id
    assert (folder / "Device.ndjson").is_file()
    db = population.server.storage.connect()
    with db.conn:
        db.execute("UPDATE fhir_exports SET expires_unix = ? WHERE id = ?",
                   (time.time() - 1, job_id))
    db.close()
    gone = ehr.get(small["output"][0]["url"])
    assert gone.status_code == 404 and "expired" in gone.json()["issue"][0]["diagnostics"]
    assert not folder.exists()


@pytest.mark.parametrize("headers, params, words", [
    ({}, {}, "Prefer: respond-async"),
    (ASYNC, {"_type": "Medication"}, "_type: got 'Medication'"),
    (ASYNC, {"_since": "yesterday"}, "_since: got 'yesterday'"),
    (ASYNC, {"_elements": "id"}, "unsupported parameter '_elements'"),
    (ASYNC, {"_outputFormat": "text/csv"}, "_outputFormat"),
])
def test_bad_kick_offs_are_operation_outcomes_that_say_what_is_allowed(ehr, headers, params,
                                                                       words):
    reply = ehr.get("/fhir/$export", headers=headers, params=params)
    assert reply.status_code == 400 and words in reply.json()["issue"][0]["diagnostics"]
