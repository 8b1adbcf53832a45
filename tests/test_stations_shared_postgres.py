"""Two consoles, stations A and B, on one PostgreSQL database: what one station records, the
other reads; ROM saves from both never lose a version; audit rows name the station; only the
station that runs a session controls its motion; a stale patient edit is refused."""

import threading
import time
import uuid

import pytest

from app.api.settings import Settings
from app.storage import Storage
from tests.api_server import client_for, seed_accounts, start_server

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}


@pytest.fixture(scope="module")
def stations(postgres_cluster, tmp_path_factory):
    """{"A": server without motion, "B": server with the session runtime}, one database."""
    url = postgres_cluster.new_database()
    tokens = seed_accounts(Storage(url))
    servers = {}
    for name, motion in (("A", False), ("B", True)):
        folder = tmp_path_factory.mktemp(f"station-{name}")
        servers[name] = start_server(Settings(
            db_path=url, station=name, start_controller=motion, start_viewer=False,
            fhir_export_dir=folder / "fhir-exports"))
        servers[name].tokens = tokens
    assert servers["B"].server.config.app.state.sessions.ready.wait(30), "no controller at B"
    yield servers
    for server in servers.values():
        server.stop()


@pytest.fixture(scope="module")
def clinicians(stations):
    clients = {name: client_for(server, "clinician") for name, server in stations.items()}
    yield clients
    for client in clients.values():
        client.close()


def _wait_finished(client, sid, timeout_s=90.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        session = client.get(f"/api/v1/sessions/{sid}").json()
        if session["status"] not in ("pending", "running"):
            return session
        time.sleep(0.1)
    pytest.fail(f"session {sid} still {session['status']}")


def _audit_stations(url: str, action: str) -> list:
    db = Storage(url).connect()
    try:
        return [r[0] for r in db.execute("SELECT station FROM audit_log WHERE action = ? "
                                         "ORDER BY id", (action,)).fetchall()]
    finally:
        db.close()


def test_a_session_run_at_b_for_a_patient_registered_at_a_is_read_whole_at_a(stations,
                                                                              clinicians):
    a, b = clinicians["A"], clinicians["B"]
    pid = a.post("/api/v1/patients", json={
        "mrn": f"ST-{uuid.uuid4().hex[:8]}", "name": "Shared Patient", "side": "right",
        "mass_kg": 70}).json()["id"]
    assert b.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    rx = b.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 3})
    assert rx.status_code == 201, rx.text
    started = b.post(f"/api/v1/prescriptions/{rx.json()['id']}/sessions",
                     json={"driver": "twin", "realtime": False})
    assert started.status_code == 202, started.text
    sid = started.json()["id"]
    session = _wait_finished(a, sid)                       # read at A, run at B
    assert (session["status"], session["station"]) == ("completed", "B"), session
    at_b = b.get(f"/api/v1/sessions/{sid}").json()
    assert session == at_b and session["samples"] >= 300
    assert a.get(f"/api/v1/sessions/{sid}/samples").content == \
        b.get(f"/api/v1/sessions/{sid}/samples").content
    report = a.get(f"/api/v1/sessions/{sid}/report.pdf", timeout=120)
    assert report.status_code == 200 and report.content.startswith(b"%PDF")
    assert report.content == b.get(f"/api/v1/sessions/{sid}/report.pdf", timeout=120).content
    fhir = client_for(stations["A"], "fhir_token")
    bundle = fhir.get(f"/fhir/Patient/{pid}/$everything").json()
    kinds = {entry["resource"]["resourceType"] for entry in bundle["entry"]}
    assert {"Patient", "ServiceRequest", "Procedure", "Observation"} <= kinds, kinds
    stop = a.post(f"/api/v1/sessions/{sid}/stop")          # A does not run B's arm
    assert stop.status_code == 409 and stop.json()["field"] == "station"
    assert stop.json()["value"] == "B" and "'B'" in stop.json()["detail"]
    url = stations["A"].settings.db_path
    assert _audit_stations(url, "patient.create")[-1] == "A"
    assert _audit_stations(url, "session.start")[-1] == "B"


def test_ten_concurrent_rom_saves_from_two_stations_make_ten_consecutive_versions(clinicians):
    pid = clinicians["A"].post("/api/v1/patients", json={
        "mrn": f"RV-{uuid.uuid4().hex[:8]}", "name": "Race", "side": "left"}).json()["id"]
    replies, start = [], threading.Barrier(10)

    def save(station: str, max_deg: int) -> None:
        rom = {**ROM, "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": max_deg}}}
        start.wait()
        replies.append(clinicians[station].put(f"/api/v1/patients/{pid}/rom", json=rom))

    threads = [threading.Thread(target=save, args=("AB"[i % 2], 90 + i)) for i in range(10)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert [r.status_code for r in replies] == [200] * 10, [r.text for r in replies]
    versions = clinicians["B"].get(f"/api/v1/patients/{pid}/rom/history").json()["versions"]
    assert sorted(v["version"] for v in versions) == list(range(1, 11))
    assert sorted(v["joints"]["elbow_flexion"]["max_deg"] for v in versions) == \
        list(range(90, 100))


def test_a_stale_patient_edit_is_refused_and_an_unconditional_one_applies(clinicians):
    a, b = clinicians["A"], clinicians["B"]
    pid = a.post("/api/v1/patients", json={
        "mrn": f"ET-{uuid.uuid4().hex[:8]}", "name": "Edit", "side": "left"}).json()["id"]
    read_at_a = a.get(f"/api/v1/patients/{pid}")
    etag = read_at_a.headers["ETag"]
    assert etag == 'W/"1"' and read_at_a.json()["revision"] == 1
    changed = b.patch(f"/api/v1/patients/{pid}", json={"name": "Edited at B"},
                      headers={"If-Match": b.get(f"/api/v1/patients/{pid}").headers["ETag"]})
    assert changed.status_code == 200 and changed.headers["ETag"] == 'W/"2"'
    stale = a.patch(f"/api/v1/patients/{pid}", json={"name": "Edited at A"},
                    headers={"If-Match": etag})
    assert stale.status_code == 409 and stale.json()["field"] == "If-Match"
    assert stale.json()["allowed"] == 'W/"2"'
    assert a.get(f"/api/v1/patients/{pid}").json()["name"] == "Edited at B"
    plain = a.patch(f"/api/v1/patients/{pid}", json={"mass_kg": 71})   # no If-Match: as today
    assert plain.status_code == 200 and plain.json()["revision"] == 3


def _within_notice_delay(check, timeout_s: float = 5.0) -> float:
    """Seconds until ``check()`` holds (a change at the other station reaches this one's
    cache with its change notice); fails after ``timeout_s``."""
    start = time.monotonic()
    while not check():
        if time.monotonic() - start > timeout_s:
            pytest.fail(f"not seen within {timeout_s} s")
        time.sleep(0.002)
    return time.monotonic() - start


def test_a_change_at_one_station_reaches_the_others_cached_reads(stations, clinicians):
    """B's cached patient list and token lookup follow A's writes: a patient A registers is
    listed at B, a token A revokes is refused at B (at A on its very next request)."""
    admin_a = client_for(stations["A"], "admin")
    issued = admin_a.post("/api/v1/tokens", json={"name": "two-station", "scopes": ["read"]})
    assert issued.status_code == 201, issued.text
    bearer = {"Authorization": f"Bearer {issued.json()['token']}"}
    at = {name: client_for(server, "anonymous") for name, server in stations.items()}
    mrn = f"NT-{uuid.uuid4().hex[:8]}"

    def listed_at_b() -> bool:
        reply = at["B"].get("/api/v1/patients", params={"q": mrn}, headers=bearer)
        assert reply.status_code == 200, reply.text
        return reply.json()["total"] == 1

    _within_notice_delay(lambda: at["B"].get("/api/v1/patients", headers=bearer)
                         .status_code == 200)
    assert not listed_at_b() and not listed_at_b()          # cached at B now
    assert clinicians["A"].post("/api/v1/patients", json={
        "mrn": mrn, "name": "Noticed", "side": "left"}).status_code == 201
    _within_notice_delay(listed_at_b)
    assert admin_a.delete(f"/api/v1/tokens/{issued.json()['id']}").status_code == 200
    assert at["A"].get("/api/v1/patients", headers=bearer).status_code == 401
    _within_notice_delay(lambda: at["B"].get("/api/v1/patients", headers=bearer)
                         .status_code == 401)
    for client in (*at.values(), admin_a):
        client.close()
