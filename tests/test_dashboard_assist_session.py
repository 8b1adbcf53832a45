"""The live assistance plot in a real browser: an assist-as-needed session on the real-time twin
with its active patient draws the assistance level as the live stream brings it, and Stop
stops it."""

import json
import uuid

from tests.api_server import login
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
    page.wait_for_function("(() => { const el = document.querySelector('#assist-chart');"
                           " const last = JSON.parse(el?.dataset.last ?? '[]');"
                           " return Number(el?.dataset.redraws) >= 3 && last.length &&"
                           " Number(el.dataset.points) > 50 &&"
                           " last.every((v) => v !== null && v < 0.99); })()", timeout=60_000)
    assert chart.locator("canvas").count() >= 1
    levels = json.loads(chart.get_attribute("data-last"))
    assert len(levels) == 2 and all(0 < v <= 0.8 for v in levels), levels   # within assist_max
    assert int(chart.get_attribute("data-points")) > 50
    screenshot(page, "assist-session-live")
    page.get_by_role("button", name="STOP", exact=True).click()
    page.wait_for_function("document.querySelector('#session-status')?.dataset.status === "
                           "'stopped'", timeout=10_000)
    page.wait_for_function("document.querySelector('#assist-chart canvas') !== null",
                           timeout=10_000)                    # the recorded plot replaces it
