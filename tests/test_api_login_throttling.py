"""Login throttling: exponential back-off per username and per client address, 429 + Retry-After.

A server of its own (its back-off state would lock the shared server's users out); it also
serves secure cookies. The server's throttle runs on a clock the tests step (the wall clock plus
what they add) instead of sleeping out each Retry-After.
"""

import time

import httpx
import pytest

from app.api.throttle import LoginThrottle
from tests.api_server import PASSWORD, seeded_server


class SteppedClock:
    """time.monotonic() plus the seconds the test has stepped it on."""

    def __init__(self) -> None:
        self.stepped_s = 0.0

    def __call__(self) -> float:
        return time.monotonic() + self.stepped_s

    def step(self, seconds: float) -> None:
        self.stepped_s += seconds


@pytest.fixture(scope="module")
def clock():
    return SteppedClock()


@pytest.fixture(scope="module")
def server(tmp_path_factory, clock):
    live = seeded_server(tmp_path_factory.mktemp("throttle"), secure_cookies=True,
                         login_free_attempts_per_user=3, login_free_attempts_per_address=6,
                         login_backoff_base_s=1.0)
    live.embedded.app.state.login_throttle.clock = clock      # the server's own throttle
    yield live
    live.stop()


def _login(server, username, password):
    return httpx.post(server.url + "/api/v1/auth/login",
                      json={"username": username, "password": password})


def test_repeated_failures_lock_the_username_even_for_the_right_password(server, clock):
    codes = [_login(server, "clinician", "not the password").status_code for _ in range(3)]
    locked = _login(server, "clinician", PASSWORD)
    assert codes == [401, 401, 401]
    wait_s = int(locked.headers["Retry-After"])
    assert locked.status_code == 429 and wait_s >= 1
    clock.step(wait_s)                        # the Retry-After passes on the throttle's clock
    assert _login(server, "clinician", PASSWORD).status_code == 200


def test_the_back_off_doubles_with_each_further_failure():
    now = [0.0]
    throttle = LoginThrottle(free_per_user=2, free_per_address=100, base_s=1.0,
                             clock=lambda: now[0])
    waits = []
    for _ in range(5):
        throttle.failed("u", "a")
        waits.append(throttle.retry_after_s("u", "a"))
        now[0] += 100
    assert waits == [0, 1, 2, 4, 8]
    throttle.succeeded("u")
    assert throttle.retry_after_s("u", "a") == 0


def test_failures_across_usernames_lock_the_client_address(server):
    for i in range(6):
        assert _login(server, f"guess{i}", "whatever password").status_code in (401, 429)
    reply = _login(server, "viewer", PASSWORD)
    assert reply.status_code == 429 and "Retry-After" in reply.headers


def test_secure_cookies_when_the_settings_ask(server, clock):
    clock.step(int(_login(server, "admin", PASSWORD).headers.get("Retry-After", 0)))
    reply = _login(server, "admin", PASSWORD)
    assert reply.status_code == 200 and "secure" in reply.headers["set-cookie"].lower()
