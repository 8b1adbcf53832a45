"""The benchmarks' clinician: only a person signed in at the console may start motion (no
bearer token), so the suites that run a session seed one and sign in as the dashboard does."""

from __future__ import annotations

import httpx

from app.accounts.passwords import hash_password, new_secret
from app.storage import users as user_store

USERNAME = "bench-clinician"


def seed_clinician(db) -> str:
    """A clinician user in ``db``; returns its (new, random) password."""
    password = new_secret()
    user_store.create_user(db, username=USERNAME, password_hash=hash_password(password),
                           role="clinician")
    return password


def signed_in(url: str, password: str, *, timeout_s: float = 60.0) -> httpx.Client:
    """A client with the clinician's session cookie, sending its CSRF token on every request."""
    client = httpx.Client(base_url=url, timeout=timeout_s)
    reply = client.post("/api/v1/auth/login", json={"username": USERNAME, "password": password})
    reply.raise_for_status()
    client.headers["X-CSRF-Token"] = reply.json()["csrf_token"]
    return client
