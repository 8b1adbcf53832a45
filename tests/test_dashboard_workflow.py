"""The clinician's workflow in a real browser against a real console: sign in, register a
patient, set the ROM, prescribe the elbow lift, preview it (curves and the 3D view), run it on
the real-time twin, watch live data (surviving a dropped websocket), press Stop, see why it
stopped, open the history. A refused prescription says why in plain words."""

import datetime
import time
import uuid

import pytest

from app.storage import sessions as session_store
from app.storage import users
from tests.dashboard_browser import (browser_context, console, page, record,  # noqa: F401
                                     screenshot, sign_in)


KEEP_SOCKETS = """(() => { const Native = window.WebSocket; window.__sockets = [];
  window.WebSocket = class extends Native {
    constructor(...args) { super(...args); window.__sockets.push(this); } }; })()"""
TICKS_HZ = """() => new Promise(done => { let n = 0; const id = setInterval(() => { n += 1; }, 40);
  setTimeout(() => { clearInterval(id); done(n); }, 1000); })"""
RAF_HZ = """() => new Promise(done => { let n = 0; const t0 = performance.now();
  const f = (now) => { n += 1; if (now - t0 < 1000) requestAnimationFrame(f); else done(n); };
  requestAnimationFrame(f); })"""


def _register_patient(page, name: str) -> None:
    page.get_by_text("Register a new patient").click()
    page.get_by_label("Medical record number").fill(f"D-{uuid.uuid4().hex[:8]}")
    page.get_by_label("Name", exact=True).fill(name)
    page.get_by_label("Treated arm").select_option("right")
    page.get_by_label("Mass (kg)").fill("72")
    page.get_by_label("Upper arm (m)").fill("0.3")
    page.get_by_label("Forearm (m)").fill("0.25")
    page.get_by_role("button", name="Register patient").click()
    page.get_by_role("heading", name=name).wait_for()


def _set_elbow_range(page, lo: int, hi: int) -> None:
    page.get_by_role("link", name="Range of motion").click()
    page.get_by_label("Elbow flexion: lowest angle in degrees").fill(str(lo))
    page.get_by_label("Elbow flexion: highest angle in degrees").fill(str(hi))
    page.get_by_role("button", name="Save as a new version").click()
    page.get_by_text("Saved as version 1.").wait_for()


def _prescribe_elbow_lift(page, repetitions: int) -> None:
    page.get_by_role("link", name="Back to the patient").click()
    page.get_by_role("link", name="Prescribe an exercise").click()
    assert page.get_by_label("Exercise", exact=True).input_value() == "elbow_lift"
    page.get_by_label("Repetitions").fill(str(repetitions))
    page.get_by_role("button", name="Plan and save the prescription").click()


def _wait(page, predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        page.wait_for_timeout(50)       # keeps Playwright's event loop turning
    pytest.fail(f"timed out waiting for {what}")


def _wait_status(page, status: str, timeout_s: float) -> None:
    banner = page.locator("#session-status")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if banner.count() and banner.get_attribute("data-status") == status:
            return
        page.wait_for_timeout(50)
    pytest.fail(f"the session did not become {status}: {banner.inner_text()!r}")


def _epoch(iso: str) -> float:
    return datetime.datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()


def test_clinician_runs_the_elbow_lift_on_the_twin_and_stops_it(console, page):
    viewer = console.server.config.app.state.viewer
    page.add_init_script(KEEP_SOCKETS)
    load_s = sign_in(page, console.url, "clinician")
    timing = page.evaluate("performance.getEntriesByType('navigation')[0].toJSON()")
    screenshot(page, "1-patients")

    _register_patient(page, "Dana Browser")
    screenshot(page, "2-patient")
    _set_elbow_range(page, 0, 100)
    page.locator("table").get_by_text("Elbow flexion: 0° to 100°").wait_for()
    screenshot(page, "3-rom")

    _prescribe_elbow_lift(page, repetitions=3)
    page.get_by_role("heading", name="Planned joint angles").wait_for()
    assert page.locator("#planned-chart canvas").count() >= 1
    rx_id = int(page.url.rsplit("/", 1)[1])
    _wait(page, lambda: ("preview", rx_id) in viewer.clients().values(), 20, "the preview iframe")
    assert page.frame_locator("iframe.viewer-frame").get_by_text("Preview").first.is_visible()
    screenshot(page, "4-prescription-preview")

    page.get_by_role("button", name="Start the session").click()
    status = page.locator("#session-status")
    _wait_status(page, "running", 30)
    sid = int(page.url.rsplit("/", 1)[1])
    page.wait_for_function("Number(document.querySelector('#connection')?.dataset.rate) >= 20",
                           timeout=10_000)
    redraws_0 = int(page.locator("#live-chart").get_attribute("data-redraws"))
    t0 = time.monotonic()
    page.wait_for_timeout(2000)
    redraw_hz = (int(page.locator("#live-chart").get_attribute("data-redraws")) - redraws_0) / \
        (time.monotonic() - t0)
    message_hz = float(page.locator("#connection").get_attribute("data-rate"))
    view_hz = _wait(page, lambda: viewer.live_rate_hz(sid) >= 30 and viewer.live_rate_hz(sid), 10,
                    "the live 3D view at 30 Hz")
    ticks_hz, frames_hz = page.evaluate(TICKS_HZ), page.evaluate(RAF_HZ)
    assert redraw_hz >= 20, (redraw_hz, message_hz)
    assert ticks_hz >= 20, f"the page's main thread is not free: {ticks_hz} of 25 timer ticks/s"
    screenshot(page, "5-session-live")

    # The connection drops: the page sees the close it would see from the network (routing the
    # stream through Playwright to cut it there would make its delivery bursty), and recovers.
    page.evaluate("window.__sockets.filter((ws) => ws.url.endsWith('/live')).at(-1).close()")
    state = "document.querySelector('#connection')?.dataset.state === '{}'"
    page.wait_for_function(state.format("reconnecting"), timeout=5_000)
    page.wait_for_function(state.format("live"), timeout=10_000)
    redraws_1 = int(page.locator("#live-chart").get_attribute("data-redraws"))
    page.wait_for_function(f"Number(document.querySelector('#live-chart').dataset.redraws) > "
                           f"{redraws_1 + 10}", timeout=5_000)
    assert page.evaluate("window.__sockets.filter((ws) => ws.url.endsWith('/live')).length") >= 2

    page.get_by_role("button", name="STOP", exact=True).click()
    clicked = time.monotonic()
    try:
        _wait_status(page, "stopped", 10)
    finally:                    # what the console says, beside what the page shows
        stored = session_store.get_session(console.server.config.app.state.storage.connect(), sid)
        print(f"\nafter STOP {time.monotonic() - clicked:.1f} s: stored {stored['status']!r} "
              f"({stored['stop_reason']!r}); controller {console.server.config.app.state.sessions.active!r}")
    assert "Reason: Stop pressed on the dashboard by clinician" in status.inner_text()
    clicked_s = int(page.locator("#stop").get_attribute("data-clicked-at")) / 1000
    page.get_by_role("heading", name="Results").wait_for()
    _wait(page, lambda: ("replay", sid) in viewer.clients().values(), 20, "the replay view")
    screenshot(page, "6-session-stopped")

    db = console.storage.connect()
    session = session_store.require_session(db, sid)
    assert session["status"] == "stopped"
    rows = list(session_store.iter_samples(db, sid))
    first_stopping = next(r for r in rows if r["phase"] == "stop")
    controller_stop_s = _epoch(session["started_at"]) + first_stopping["t_s"] - rows[0]["t_s"]
    stop_to_controller_ms = (controller_stop_s - clicked_s) * 1e3
    stop_to_recorded_ms = (_epoch(session["ended_at"]) - clicked_s) * 1e3
    assert stop_to_controller_ms < 1000, stop_to_controller_ms

    page.get_by_role("link", name="Session history", exact=True).click()
    row = page.locator(f"tr[data-session='{sid}']")
    row.wait_for()
    assert "Stopped" in row.inner_text() and "Stop pressed on the dashboard" in row.inner_text()
    csv = page.request.get(console.url + row.get_by_role("link", name="CSV").get_attribute("href"))
    assert csv.ok and csv.headers["content-type"].startswith("text/csv")
    screenshot(page, "7-history")
    record("workflow", {
        "sign_in_to_patient_list_s": round(load_s, 3),
        "dom_content_loaded_ms": round(timing["domContentLoadedEventEnd"], 1),
        "load_event_ms": round(timing["loadEventEnd"], 1),
        "live_messages_per_s": message_hz, "live_plot_redraws_per_s": round(redraw_hz, 1),
        "page_timer_ticks_per_s_of_25": ticks_hz, "page_frames_presented_per_s": frames_hz,
        "live_3d_view_updates_per_s": round(view_hz, 1),
        "stop_click_to_controller_stopping_ms": round(stop_to_controller_ms, 1),
        "stop_click_to_session_recorded_stopped_ms": round(stop_to_recorded_ms, 1),
        "controller_stop_latency_ms": session["metrics"].get("stop_latency_ms"),
        "recorded_s": round(rows[-1]["t_s"] - rows[0]["t_s"], 2),
        "started_to_ended_wall_s": round(_epoch(session["ended_at"])
                                         - _epoch(session["started_at"]), 2)})


def test_a_refused_prescription_says_why_in_plain_words(console, page):
    sign_in(page, console.url, "clinician")
    _register_patient(page, "Robin Refused")
    _set_elbow_range(page, 40, 60)
    _prescribe_elbow_lift(page, repetitions=1)
    refusal = page.get_by_role("alert")
    refusal.wait_for()
    text = refusal.inner_text()
    assert "The planned motion is refused: elbow flexion would reach 90.0°" in text
    assert "this patient's range allows 40.0° to 60.0°" in text
    assert "/prescriptions/" not in page.url
    screenshot(page, "8-refused-prescription")


def test_an_admin_adds_a_user_and_issues_and_revokes_a_token(console, page):
    sign_in(page, console.url, "admin")
    page.get_by_role("link", name="Users").click()
    page.get_by_label("User name").fill("nurse1")
    page.get_by_label("Password").fill("a long enough password")
    page.get_by_role("button", name="Add the user").click()
    page.get_by_role("cell", name="nurse1", exact=True).wait_for()
    page.get_by_label("Role of nurse1").select_option("viewer")
    page.wait_for_function("[...document.querySelectorAll('select')].some((s) => s.value === "
                           "'viewer' && s.getAttribute('aria-label') === 'Role of nurse1')")
    screenshot(page, "9-admin-users")

    page.get_by_role("link", name="API tokens").first.click()
    page.get_by_label("What it is for").fill("ehr")
    page.get_by_role("button", name="Issue the token").click()
    secret = page.locator("#token-secret")
    secret.wait_for()
    token = secret.inner_text()
    assert len(token) > 20 and token not in page.locator("table").inner_text()
    with console.storage.connect() as db:
        assert [t["name"] for t in users.list_tokens(db)].count("ehr") == 1
    page.once("dialog", lambda dialog: dialog.accept())
    page.get_by_role("button", name="Revoke ehr").click()
    page.get_by_role("button", name="Revoke ehr").wait_for(state="detached")
    screenshot(page, "10-admin-tokens")
