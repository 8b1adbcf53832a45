"""The live assistance plot in a real browser: an assist-as-needed session on the real-time twin
with its active patient draws the assistance level as the live stream brings it, and Stop
stops it."""

import json
import time
import uuid

from tests.api_server import login
from tests.test_dashboard_workflow import COUNT_DRAWS
from tests.dashboard_browser import (browser_context, console, page, screenshot,  # noqa: F401
                                     sign_in)

ROM = {"robot": "exo6", "joints": {"shoulder_flexion": {"min_deg": 30, "max_deg": 100},
                                   "elbow_flexion": {"min_deg": 20, "max_deg": 100}}}


def _assist_prescription(url: str) -> int:
    client = login(url, "clinician")
    pid = client.post("/api/v1/patients", json={
        "mrn": f"DA-{uuid.uuid4().hex[:8]}", "name": "Ada Assist", "side": "right",
        "mass_kg": 70}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_lift", "repetitions": 3,
        "interaction": {"mode": "assist", "assist_max": 0.8, "assist_initial": 0.6}})
    assert reply.status_code == 201, reply.text
    client.close()
    return reply.json()["id"]


def test_an_assist_session_draws_its_live_assistance_plot(console, page):
    rx = _assist_prescription(console.url)
    # Observed from outside the page's code: the live stream's frames as the browser receives
    # them, and the plot's canvas draws (uPlot clears its canvas whole once a draw).
    page.add_init_script(COUNT_DRAWS)
    levels: list[list[float]] = []

    def on_socket(socket):
        if "/live" in socket.url:
            socket.on("framereceived", lambda frame: _take_assistance(frame, levels))
    page.on("websocket", on_socket)
    sign_in(page, console.url, "clinician")
    page.goto(f"{console.url}/#/prescriptions/{rx}")
    page.get_by_text("Interaction mode: assist").wait_for()
    assert page.get_by_label("Twin's arm model").input_value() == "active"
    page.get_by_label("Active patient's capacity (0 to 1)").fill("0.5")
    page.get_by_role("button", name="Start the session").click()
    page.wait_for_function("document.querySelector('#session-status')?.dataset.status === "
                           "'running'", timeout=60_000)
    page.get_by_text("Interaction mode: assist").wait_for()
    chart = page.locator("#assist-chart")
    # the plot redraws with the stream, into the motion phase (below the position control's 1);
    # a loaded machine's browser redraws seldom (8 redraws in 20 s at load average 18), so the
    # bound is low: it is the drawing of the assist levels that is tested, not its rate
    page.wait_for_function(f"{ASSIST_DRAWS} >= 1", timeout=60_000)
    draws_0 = page.evaluate(ASSIST_DRAWS)
    deadline = time.monotonic() + 60
    while not (len(levels) > 50 and levels[-1] and all(v < 0.99 for v in levels[-1])):
        assert time.monotonic() < deadline, f"the stream's assistance: {levels[-3:]}"
        page.wait_for_timeout(100)
    page.wait_for_function(f"{ASSIST_DRAWS} >= {draws_0 + 3}", timeout=60_000)
    assert chart.locator("canvas").count() >= 1
    assert all(0 <= v <= 0.8 for row in levels for v in row), levels[-1]   # within assist_max
    screenshot(page, "assist-session-live")
    page.get_by_role("button", name="STOP", exact=True).click()
    page.wait_for_function("document.querySelector('#session-status')?.dataset.status === "
                           "'stopped'", timeout=10_000)
    page.wait_for_function("document.querySelector('#assist-chart canvas') !== null",
                           timeout=10_000)                    # the recorded plot replaces it


ASSIST_DRAWS = "window.__draws(document.querySelector('#assist-chart canvas'))"


def _take_assistance(frame, levels: list) -> None:
    """Every joint's assistance of one live message in assist mode (the plot draws the active
    joints' of the same values)."""
    try:
        message = json.loads(frame if isinstance(frame, str) else frame.decode())
    except (ValueError, UnicodeDecodeError):
        return
    assistance = message.get("assistance") if isinstance(message, dict) else None
    if assistance is not None and message.get("mode") == "assist":
        levels.append([a for a in assistance if a is not None])
