"""A clinician's custom exercise in a real browser against a real console: import a motion
capture on the prescribe page, preview it (the captured motion as a dashed ghost beside the
planned one), save it, prescribe it from the exercise list beside the templates, run it on the
twin, and get the report that names its source."""

import io
import json
import time

import pytest
from pypdf import PdfReader

from app.storage import sessions as session_store
from tests.dashboard_browser import (browser_context, console, page,  # noqa: F401
                                     patient_to_prescribe, screenshot, sign_in)
from tests.test_api_custom_exercises import reach_recording


def test_a_captured_exercise_is_imported_previewed_saved_prescribed_run_and_reported(
        console, page, tmp_path):
    synthetic = reach_recording(tmp_path / "reach.tsv")
    sign_in(page, console.url, "clinician")
    patient_to_prescribe(page, "Casey Capture", elbow_deg=(0, 100))
    page.get_by_role("heading", name="Import a motion capture").wait_for()

    page.get_by_label("Motion capture file").set_input_files(str(tmp_path / "reach.tsv"))
    page.get_by_label("Marker map (JSON)").fill(json.dumps(synthetic.marker_map))
    page.get_by_label("Save it under the name").fill("reach and back")
    page.get_by_role("button", name="Preview the capture").click()
    page.get_by_text("Preview: not saved.").wait_for()
    chart = page.locator("#capture-chart")
    assert chart.locator("canvas").count() >= 1
    assert int(chart.get_attribute("data-series")) >= 4            # planned + captured ghosts
    assert page.get_by_text("shoulder_flexion captured").count() >= 1
    screenshot(page, "11-capture-preview")

    page.get_by_role("button", name="Save as the patient's exercise").click()
    page.get_by_text("Saved as custom-").wait_for()
    chosen = page.get_by_label("Exercise", exact=True).input_value()
    assert chosen.startswith("custom-")
    page.get_by_role("button", name="Plan and save the prescription").click()
    page.get_by_role("heading", name="Planned joint angles").wait_for()
    page.get_by_role("button", name="Start the session").click()
    status = page.locator("#session-status")
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and status.get_attribute("data-status") != "completed":
        if status.count() and status.get_attribute("data-status") in ("stopped", "aborted"):
            pytest.fail(status.inner_text())
        page.wait_for_timeout(100)
    if status.get_attribute("data-status") != "completed":    # what the console says, beside
        sid = int(page.url.rsplit("/", 1)[1])                    # what the page shows
        stored = session_store.get_session(console.server.config.app.state.storage.connect(), sid)
        pytest.fail(f"the page shows {status.inner_text()!r}; the console stored "
                    f"{stored['status']!r} ({stored['stop_reason']!r}), started "
                    f"{stored['started_at']}, ended {stored['ended_at']}")
    sid = int(page.url.rsplit("/", 1)[1])
    screenshot(page, "12-capture-session")
    report = page.request.get(console.url + f"/api/v1/sessions/{sid}/report.pdf")
    assert report.ok
    text = " ".join(p.extract_text() for p in PdfReader(io.BytesIO(report.body())).pages)
    assert "motion capture reach.tsv" in " ".join(text.split())
