"""The console as a built wheel installs and runs from anywhere: ``models/``, ``migrations/`` and
``web/`` travel inside it (``app/_data``), found by :func:`app.resources.data_dir`.

The wheel is built from this checkout by pip (the real build backend) and installed with
``--target`` beside the test environment's dependencies; everything runs from another folder,
with the installed package first on the path, so a file found through the checkout would show."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.api.embedded import free_port

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT),
                    "-w", str(folder / "dist")], check=True, capture_output=True)
    wheel, = (folder / "dist").glob("rehab_console-*.whl")
    site = folder / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(site), str(wheel)], check=True, capture_output=True)
    elsewhere = folder / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site), "REHAB_DB": str(elsewhere / "console.db")}
    return site, elsewhere, env


def test_the_installed_package_is_the_wheel_not_the_checkout(installed):
    site, elsewhere, env = installed
    where = subprocess.run([sys.executable, "-c", "import app, app.resources as r; "
                            "print(app.__file__); print(r.data_dir('models'))"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, check=True)
    package, models = where.stdout.split()
    assert Path(package).is_relative_to(site), package
    assert Path(models) == site / "app" / "_data" / "models"


def test_the_installed_rehab_plans_the_elbow_lift_from_another_folder(installed):
    site, elsewhere, env = installed
    plan = subprocess.run([str(site / "bin" / "rehab"), "plan", "elbow_lift", "--robot", "exo6",
                           "--json"], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert plan.returncode == 0, plan.stderr
    assert json.loads(plan.stdout)["robot"] == "exo6"


def test_the_installed_rehab_serves_the_dashboard_and_stops_cleanly_on_sigterm(installed):
    site, elsewhere, env = installed
    port, viewer_port = free_port(), free_port()
    env = {**env, "REHAB_ADMIN_PASSWORD": "an installed admin password"}
    process = subprocess.Popen([str(site / "bin" / "rehab"), "serve", "--port", str(port),
                                "--viewer-port", str(viewer_port)], cwd=elsewhere, env=env,
                               text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               start_new_session=True)
    try:
        page = _get_when_up(f"http://127.0.0.1:{port}/", process)
        assert page.status_code == 200 and "<title>Rehab console" in page.text
        assert httpx.get(f"http://127.0.0.1:{port}/js/main.js", timeout=5).status_code == 200
    finally:
        os.killpg(process.pid, signal.SIGTERM)          # as systemd stops a service
        out, _ = process.communicate(timeout=30)
    assert process.returncode in (0, -signal.SIGTERM), out
    assert "Traceback" not in out, out


def _get_when_up(url, process) -> httpx.Response:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        assert process.poll() is None, process.stdout.read()
        try:
            return httpx.get(url, timeout=5)
        except httpx.TransportError:
            time.sleep(0.3)
    raise AssertionError("the installed rehab serve did not answer")
