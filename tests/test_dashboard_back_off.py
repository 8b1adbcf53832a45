"""The spasm back-off in the dashboard, in Debian's Chromium against a real console: set in the
prescribe form's Spasm response, stored as the prescription's back_off, shown on its page; left
empty, none (the arm holds)."""

import uuid
from contextlib import closing

import pytest
from playwright.sync_api import expect

from tests.api_server import client_for, seeded_server
from tests.dashboard_browser import browser_context, page, sign_in  # noqa: F401


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    """A console without the controller: prescribing moves nothing."""
    live = seeded_server(tmp_path_factory.mktemp("dashboard-back-off"))
    yield live
    live.stop()


def _patient(console) -> int:
    with closing(client_for(console, "clinician")) as clinician:
        pid = clinician.post("/api/v1/patients", json={
            "mrn": f"BO-{uuid.uuid4().hex[:8]}", "name": "Bo Backoff", "side": "right"}).json()["id"]
        rom = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}}}
        assert clinician.put(f"/api/v1/patients/{pid}/rom", json=rom).status_code == 200
    return pid


def _stored(console, rx: int) -> dict:
    with closing(client_for(console, "viewer")) as viewer:
        return viewer.get(f"/api/v1/prescriptions/{rx}").json()


@pytest.mark.parametrize("distance, fraction, stored", [
    ("3", "0.5", {"distance_deg": 3.0, "speed_fraction": 0.5}), ("", "", None)])
def test_the_back_off_is_set_stored_and_shown(console, page, distance, fraction, stored):
    pid = _patient(console)
    sign_in(page, console.url, "clinician")
    page.goto(f"{console.url}/#/patients/{pid}/prescribe")
    page.get_by_text("Spasm response").click()
    page.get_by_label("Back off after a spasm stop by (°)").fill(distance)
    page.get_by_label("Back-off speed (share of the velocity cap)").fill(fraction)
    page.get_by_role("button", name="Plan and save the prescription").click()
    page.wait_for_url("**/#/prescriptions/*")
    rx = int(page.url.rsplit("/", 1)[1])
    assert _stored(console, rx)["back_off"] == stored
    shown = "back off 3.0° at 0.50 of the velocity cap" if stored else \
        "the arm holds where it stopped"
    expect(page.locator("#back-off")).to_contain_text(shown)
