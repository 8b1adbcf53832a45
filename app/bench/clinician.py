"""The benchmarks' accounts: only a person signed in at the console may start motion (no
bearer token), so the suites that run a session seed a clinician and sign in as the dashboard
does; the suites that load the REST API issue a token. Both go through
:mod:`app.accounts.credentials`, as the console's own accounts do, audit rows included."""

from __future__ import annotations

from collections.abc import Iterable

import httpx

from app.accounts.credentials import Actor, create_user, issue_token
from app.accounts.passwords import new_secret

USERNAME = "bench-clinician"
BENCH = Actor(kind="bench", name="bench", role=None, method="CLI", path="rehab bench")


def seed_clinician(db) -> str:
    """A clinician user in ``db``; returns its (new, random) password."""
    password = new_secret()
    create_user(db, username=USERNAME, password=password, role="clinician", actor=BENCH)
    return password


def bench_token(db, *, name: str = "bench", scopes: Iterable[str] = ("read",)) -> str:
    """A new API token in ``db``; returns its secret."""
    return issue_token(db, name=name, scopes=scopes, actor=BENCH)["token"]


def signed_in(url: str, password: str, *, timeout_s: float = 60.0) -> httpx.Client:
    """A client with the clinician's session cookie, sending its CSRF token on every request."""
    client = httpx.Client(base_url=url, timeout=timeout_s)
    reply = client.post("/api/v1/auth/login", json={"username": USERNAME, "password": password})
    reply.raise_for_status()
    client.headers["X-CSRF-Token"] = reply.json()["csrf_token"]
    return client
