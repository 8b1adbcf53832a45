"""Leaving a page ends what it started: a live session page closes its websocket (and its Esc
handler) when the clinician goes elsewhere, whether its stream was already live or the page was
still rendering; the session itself keeps running (leaving is not a stop)."""

import time
import uuid

import pytest

from app.storage import sessions as session_store
from tests.api_server import login
from tests.dashboard_browser import browser_context, console, page, sign_in  # noqa: F401

KEEP_SOCKETS = """(() => { const Native = window.WebSocket; window.__sockets = [];
  window.WebSocket = class extends Native {
    constructor(...args) { super(...args); window.__sockets.push(this); } }; })()"""
OPEN_LIVE = ("window.__sockets.filter((ws) => ws.url.endsWith('/live') && ws.readyState <= 1)"
             ".length")
ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}}}


@pytest.fixture(scope="module")
def running_session(console):
    """A real-time session of a minute on the twin, started by a clinician at the console."""
    client = login(console.url, "clinician")
    pid = client.post("/api/v1/patients", json={
        "mrn": f"LV-{uuid.uuid4().hex[:8]}", "name": "Leaving Patient", "side": "right",
        "mass_kg": 70, "upper_arm_m": 0.30, "forearm_m": 0.25}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    rx = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 12, "duration_s": 5})
    assert rx.status_code == 201, rx.text
    reply = client.post(f"/api/v1/prescriptions/{rx.json()['id']}/sessions",
                        json={"driver": "twin", "realtime": True})
    assert reply.status_code == 202, reply.text
    sid = reply.json()["id"]
    deadline = time.monotonic() + 30
    while client.get(f"/api/v1/sessions/{sid}").json()["status"] != "running":
        assert time.monotonic() < deadline, "the session did not start"
        time.sleep(0.1)
    yield sid
    client.post(f"/api/v1/sessions/{sid}/stop", json={"reason": "test over"})
    client.close()


def _open_live_sockets(page) -> int:
    return page.evaluate(OPEN_LIVE)


def _still_running(console, sid) -> None:
    """Leaving the page was no stop: the session is still the controller's (or says why not)."""
    if console.server.config.app.state.sessions.active != sid:
        stored = session_store.get_session(console.server.config.app.state.storage.connect(), sid)
        pytest.fail(f"session {sid} is {stored['status']}: {stored['stop_reason']}")


def test_leaving_a_live_session_page_closes_its_websocket(console, page, running_session):
    page.add_init_script(KEEP_SOCKETS)
    sign_in(page, console.url, "clinician")
    page.goto(f"{console.url}/#/sessions/{running_session}")
    page.wait_for_function("document.querySelector('#connection')?.dataset.state === 'live'",
                           timeout=20_000)
    assert _open_live_sockets(page) == 1
    page.get_by_role("link", name="Patient and session history").click()
    page.get_by_role("heading", name="Leaving Patient").wait_for()
    page.wait_for_function(f"{OPEN_LIVE} === 0", timeout=2_000)
    page.wait_for_timeout(1500)                  # no reconnection follows
    assert _open_live_sockets(page) == 0
    page.keyboard.press("Escape")                # the Esc handler went with the page
    page.wait_for_timeout(300)
    _still_running(console, running_session)


def test_leaving_a_session_page_while_it_renders_starts_no_stream(console, page,
                                                                  running_session):
    page.add_init_script(KEEP_SOCKETS)
    sign_in(page, console.url, "clinician")
    page.goto(f"{console.url}/#/sessions/{running_session}")
    page.evaluate("location.hash = '#/patients'")      # before its fetches have answered
    page.get_by_role("heading", name="Patients").wait_for()
    page.wait_for_timeout(2000)
    assert _open_live_sockets(page) == 0
    assert page.locator("#session-status").count() == 0    # nothing of it was drawn
    _still_running(console, running_session)
