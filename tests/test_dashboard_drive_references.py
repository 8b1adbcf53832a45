"""The dashboard's controller panel shows the station's drive references, in Chromium against a
real console driving CANopen (simulated drives on the virtual bus, the controller process, a
SQLite file): after a session each exo6 axis reads referenced, by a confirmed pose, when and by
whom; an axis whose drive lost power (stored as the session recorder stores it) reads not
referenced, with the reason."""

import uuid

import pytest

from app.api.settings import Settings
from app.storage import Storage, write_transaction
from app.storage import drive_references as store
from tests.api_server import login, seed_accounts, start_server, wait_for_session
from tests.dashboard_browser import browser_context, page, screenshot, sign_in  # noqa: F401


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    settings = Settings(db_path=tmp_path_factory.mktemp("dashboard-drives") / "console.db",
                        start_controller=True, start_viewer=False, driver="canopen",
                        station="ward-3")
    seed_accounts(Storage(settings.db_path))
    live = start_server(settings)
    assert live.server.config.app.state.sessions.ready.wait(30), "the controller did not start"
    yield live
    live.stop()


def _canopen_session(url: str) -> None:
    client = login(url, "clinician")
    pid = client.post("/api/v1/patients", json={"mrn": f"DD-{uuid.uuid4().hex[:8]}",
                                                "name": "Drives", "side": "right"}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo6", "joints": {}}
                      ).status_code == 200
    rx = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 2}).json()
    sid = client.post(f"/api/v1/prescriptions/{rx['id']}/sessions",
                      json={"driver": "canopen"}).json()["id"]
    assert wait_for_session(client, sid, ("completed", "stopped", "aborted"), timeout_s=120
                            )["status"] == "completed"
    client.close()


def test_the_controller_panel_shows_each_axis_referenced_or_not(console, page):
    _canopen_session(console.url)
    db = console.storage.connect()
    with write_transaction(db):
        store.record_reference(db, station="ward-3", robot="exo7", joint="elbow_flexion",
                               node_id=4, referenced=False,
                               reason="the drive lost power since the reference")
    db.close()
    sign_in(page, console.url, "viewer")
    summary = page.locator("#drive-references summary")
    summary.wait_for()
    assert summary.inner_text() == "Drives: 6 of 7 axes referenced"
    summary.click()
    items = page.locator("#drive-references li")
    assert items.count() == 7
    elbow = page.locator("#drive-references li[data-joint='elbow_flexion'][data-referenced='yes']")
    text = elbow.inner_text()
    assert text.startswith("exo6 · Elbow flexion (node 4): referenced (confirmed pose) on ")
    assert text.endswith(", by simulation: the pose the simulated arm starts in")
    lost = page.locator("#drive-references li[data-referenced='no']")
    assert lost.count() == 1
    assert lost.inner_text().startswith("exo7 · Elbow flexion (node 4): not referenced — the "
                                        "drive lost power since the reference")
    screenshot(page, "20-drive-references")
    page.wait_for_timeout(2500)                          # a poll later, it stays open
    assert page.locator("#drive-references").get_attribute("open") is not None
