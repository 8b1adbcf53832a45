"""The dashboard's browser tests: a real console (uvicorn, the controller process with the twin,
the 3D viewer) and Debian's Chromium driven by Playwright, never a downloaded browser.

A missing /usr/bin/chromium fails the test (the README's test command installs it); it is
never a skip. Screenshots and the measured numbers go to ``test-artifacts/dashboard/``
(git-ignored).
"""

from __future__ import annotations

import json
import shutil
import time
import uuid
from pathlib import Path

import pytest

from app.api.embedded import free_port
from app.api.settings import Settings
from app.storage import Storage
from tests.api_server import PASSWORD, seed_accounts, start_server

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
ARTEFACTS = Path(__file__).resolve().parents[1] / "test-artifacts" / "dashboard"


def require_chromium() -> str:
    if not CHROMIUM.is_file() or shutil.which(str(CHROMIUM)) is None:
        pytest.fail("Debian's Chromium is missing at /usr/bin/chromium: install it with "
                    "`apt-get install -y chromium` (the README's test command does)")
    return str(CHROMIUM)


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    """A console with the controller and the viewer, seeded users (password PASSWORD)."""
    settings = Settings(db_path=tmp_path_factory.mktemp("dashboard") / "console.db",
                        start_controller=True, start_viewer=True, viewer_port=free_port())
    seed_accounts(Storage(settings.db_path))
    live = start_server(settings)
    assert live.server.config.app.state.sessions.ready.wait(30), "the controller did not start"
    yield live
    live.stop()


@pytest.fixture(scope="module")
def browser_context(tmp_path_factory):
    from playwright.sync_api import sync_playwright
    executable = require_chromium()
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=executable,
            headless=True, args=CHROMIUM_ARGS, viewport={"width": 1440, "height": 1000})
        yield context
        context.close()


@pytest.fixture
def page(browser_context):
    page = browser_context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.errors = errors
    yield page
    page.close()
    assert errors == [], f"the page raised: {errors}"


def sign_in(page, url: str, username: str) -> float:
    """Open the dashboard, sign in; returns seconds from navigation to the patient list shown."""
    start = time.perf_counter()
    page.goto(url + "/")
    page.get_by_label("User name").fill(username)
    page.get_by_label("Password").fill(PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    page.get_by_role("heading", name="Patients").wait_for()
    return time.perf_counter() - start


def patient_to_prescribe(page, name: str, elbow_deg: tuple[int, int]) -> None:
    """Register patient ``name`` (right arm, 70 kg), save an elbow flexion range ``elbow_deg``
    (lowest, highest) on the default robot, and open the patient's prescribe page."""
    page.get_by_text("Register a new patient").click()
    page.get_by_label("Medical record number").fill(f"D-{uuid.uuid4().hex[:8]}")
    page.get_by_label("Name", exact=True).fill(name)
    page.get_by_label("Treated arm").select_option("right")
    page.get_by_label("Mass (kg)").fill("70")
    page.get_by_role("button", name="Register patient").click()
    page.get_by_role("heading", name=name).wait_for()
    page.get_by_role("link", name="Range of motion").click()
    page.get_by_label("Elbow flexion: lowest angle in degrees").fill(str(elbow_deg[0]))
    page.get_by_label("Elbow flexion: highest angle in degrees").fill(str(elbow_deg[1]))
    page.get_by_role("button", name="Save as a new version").click()
    page.get_by_text("Saved as version 1.").wait_for()
    page.get_by_role("link", name="Back to the patient").click()
    page.get_by_role("link", name="Prescribe an exercise").click()


def screenshot(page, name: str) -> None:
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTEFACTS / f"{name}.png"), full_page=True)


def record(name: str, values: dict) -> None:
    """Keep a measurement beside the screenshots (``measurements.json``)."""
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTEFACTS / "measurements.json"
    data = json.loads(path.read_text()) if path.is_file() else {}
    data[name] = values
    path.write_text(json.dumps(data, indent=2))
