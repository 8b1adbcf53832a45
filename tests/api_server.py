"""A real console server for the API tests: uvicorn on a free local port, a real database.

``seeded_server`` makes one (users admin, clinician and viewer with PASSWORD, a token per
scope) on a SQLite file in ``directory`` or on the database ``db`` (a PostgreSQL URL);
``api_server`` (session-scoped) is the shared one, without the session runtime, once on each
engine (every test that uses it runs on SQLite and on PostgreSQL); ``api`` gives one logged-in
client per principal of the authorisation matrix.
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass, field

import httpx
import pytest

from app.api.embedded import EmbeddedServer, serve_in_thread
from app.accounts.passwords import hash_password, new_bearer_token, secret_hash
from app.api.settings import Settings
from app.storage import Storage
from app.storage import users as user_store
from tests.storage_fixtures import ENGINES

PASSWORD = "correct horse battery staple"
ROLES = ("admin", "clinician", "viewer")
TOKEN_SCOPES = {"read_token": ["read"], "write_token": ["write"], "fhir_token": ["fhir"]}
PRINCIPALS = ("anonymous", *ROLES, *TOKEN_SCOPES)


@dataclass
class LiveServer:
    """A console served from a thread (``app.api.embedded``), with the seeded tokens."""

    embedded: EmbeddedServer
    tokens: dict[str, str] = field(default_factory=dict)

    @property
    def url(self) -> str:
        return self.embedded.url

    @property
    def settings(self) -> Settings:
        return self.embedded.settings

    @property
    def server(self):
        return self.embedded.server

    @property
    def storage(self) -> Storage:
        return Storage(self.settings.db_path)

    def stop(self) -> None:
        self.embedded.stop()


def start_server(settings: Settings) -> LiveServer:
    return LiveServer(serve_in_thread(settings))


def seeded_server(directory, *, db: str | None = None, **settings) -> LiveServer:
    """A server on a new database (in ``directory``, or ``db``) with the matrix's users and
    tokens; without the session runtime unless ``start_controller=True`` is given."""
    options = {"start_controller": False, "start_viewer": False,
               "fhir_export_dir": directory / "fhir-exports", **settings}
    config = Settings(db_path=db or directory / "console.db", **options)
    tokens = seed_accounts(Storage(config.db_path))
    server = start_server(config)
    server.tokens = tokens
    return server


def controller_server(directory, **settings) -> LiveServer:
    """``seeded_server`` with the session runtime, once its controller process is ready."""
    server = seeded_server(directory, **{"start_controller": True, **settings})
    assert server.server.config.app.state.sessions.ready.wait(30), "no controller process"
    return server


def new_patient(client, mrn_prefix: str) -> int:
    """A new right-sided patient (a unique MRN with ``mrn_prefix``); its id."""
    reply = client.post("/api/v1/patients", json={
        "mrn": f"{mrn_prefix}-{uuid.uuid4().hex[:12]}", "name": f"{mrn_prefix} Patient",
        "side": "right"})
    assert reply.status_code == 201, reply.text
    return reply.json()["id"]


def wait_for_session(client, sid, statuses, timeout_s=60.0, poll_s=0.02) -> dict:
    """The session once its status is one of ``statuses``; the test fails after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        session = client.get(f"/api/v1/sessions/{sid}").json()
        if session["status"] in statuses:
            return session
        if time.monotonic() > deadline:
            pytest.fail(f"session {sid} stayed {session['status']}: {session['stop_reason']}")
        time.sleep(poll_s)


def seed_accounts(storage: Storage) -> dict[str, str]:
    """A user per role (password PASSWORD) and a token per scope; returns the tokens."""
    storage.migrate()
    db = storage.connect()
    password_hash = hash_password(PASSWORD)
    for role in ROLES:
        user_store.create_user(db, username=role, password_hash=password_hash, role=role)
    tokens = {}
    for name, scopes in TOKEN_SCOPES.items():
        tokens[name] = new_bearer_token()
        user_store.create_token(db, name=name, token_hash=secret_hash(tokens[name]),
                                scopes=scopes, created_by="test")
    db.close()
    return tokens


def login(url: str, username: str, password: str = PASSWORD) -> httpx.Client:
    """A client holding the session cookie, sending the CSRF token on every request."""
    client = httpx.Client(base_url=url, timeout=30)
    reply = client.post("/api/v1/auth/login", json={"username": username, "password": password})
    assert reply.status_code == 200, reply.text
    client.headers["X-CSRF-Token"] = reply.json()["csrf_token"]
    return client


def client_for(server: LiveServer, principal: str) -> httpx.Client:
    if principal == "anonymous":
        return httpx.Client(base_url=server.url, timeout=30)
    if principal in ROLES:
        return login(server.url, principal)
    return httpx.Client(base_url=server.url, timeout=30,
                        headers={"Authorization": f"Bearer {server.tokens[principal]}"})


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """A module's server with the session runtime (import it with ``clinician``)."""
    live = controller_server(tmp_path_factory.mktemp("controller"))
    yield live
    live.stop()


@pytest.fixture(scope="module")
def clinician(server):
    """A clinician signed in at the module's ``server``."""
    client = client_for(server, "clinician")
    yield client
    client.close()


@pytest.fixture(scope="session", params=ENGINES)
def api_server(request, tmp_path_factory):
    db = (request.getfixturevalue("postgres_cluster").new_database()
          if request.param == "postgresql" else None)
    server = seeded_server(tmp_path_factory.mktemp("api"), db=db)
    yield server
    server.stop()


@pytest.fixture(scope="session")
def api(api_server) -> dict[str, httpx.Client]:
    """One client per principal: anonymous, admin, clinician, viewer and the three tokens."""
    clients = {name: client_for(api_server, name) for name in PRINCIPALS}
    yield clients
    for client in clients.values():
        client.close()
