"""``rehab serve``, ``rehab users add``, ``rehab tokens add`` on a real database file."""

import contextlib
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.api.embedded import free_port
from app.accounts.passwords import secret_hash, verify_password
from app.cli import main
from app.storage import Storage
from app.storage import sessions, users
from tests.storage_fixtures import new_session

ROOT = Path(__file__).resolve().parents[1]


def _run(argv, stdin="") -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    old = sys.stdin
    sys.stdin = io.StringIO(stdin)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    finally:
        sys.stdin = old
    return code, out.getvalue(), err.getvalue()


def test_users_add_reads_the_password_from_stdin(tmp_path):
    db_path = tmp_path / "c.db"
    code, out, _ = _run(["users", "add", "nurse", "--role", "clinician", "--db", str(db_path)],
                        stdin="a long enough password\n")
    assert code == 0 and "nurse" in out
    user = users.user_for_login(Storage(db_path).connect(), "nurse")
    assert user["role"] == "clinician"
    assert verify_password(user["password_hash"], "a long enough password")
    assert not verify_password(user["password_hash"], "a long enough password\n")


@pytest.mark.parametrize("argv, stdin, named", [
    (["users", "add", "nurse", "--role", "clinician"], "short\n", "password"),
    (["users", "add", "bad name", "--role", "viewer"], "a long enough password\n", "username"),
    (["users", "add", "nurse", "--role", "boss"], "", "--role"),
])
def test_bad_user_arguments_exit_2_naming_them(tmp_path, argv, stdin, named):
    code, out, err = _run([*argv, "--db", str(tmp_path / "c.db")], stdin=stdin)
    assert code == 2 and named in err and len(err.strip().splitlines()) == 1


def test_a_user_name_is_taken_once(tmp_path):
    argv = ["users", "add", "twice", "--role", "viewer", "--db", str(tmp_path / "c.db")]
    assert _run(argv, "a long enough password\n")[0] == 0
    code, _, err = _run(argv, "a long enough password\n")
    assert code == 2 and "username" in err


def test_tokens_add_prints_the_token_alone_and_stores_only_its_hash(tmp_path):
    db_path = tmp_path / "c.db"
    code, out, _ = _run(["tokens", "add", "ehr", "--scopes", "read", "fhir",
                         "--db", str(db_path)])
    token = out.strip()
    assert code == 0 and out == token + "\n" and " " not in token
    db = Storage(db_path).connect()
    stored = users.active_token(db, secret_hash(token))
    assert (stored["name"], stored["scopes"]) == ("ehr", ["read", "fhir"])
    assert token not in json.dumps(db.execute("SELECT * FROM api_tokens").fetchall())


def test_db_defaults_to_rehab_db(tmp_path, monkeypatch):
    monkeypatch.setenv("REHAB_DB", str(tmp_path / "env.db"))
    assert _run(["tokens", "add", "x"])[0] == 0
    assert (tmp_path / "env.db").is_file()


def _serve(db_path, port, env):
    return subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                             "--db", str(db_path)], cwd=ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _wait_for_login(url, password, process) -> httpx.Response:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        assert process.poll() is None, process.stdout.read()
        try:
            return httpx.post(url + "/api/v1/auth/login",
                              json={"username": "admin", "password": password}, timeout=5)
        except httpx.TransportError:
            time.sleep(0.2)
    raise AssertionError("rehab serve did not answer")


def _stop(process) -> str:
    process.terminate()
    try:
        out, _ = process.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        out, _ = process.communicate()
    return out


def _running_session(db_path) -> int:
    storage = Storage(db_path)
    storage.migrate()
    db = storage.connect()
    sid = new_session(db, mrn="CRASH")["id"]
    sessions.update_session(db, sid, status="running")
    return sid


def test_serve_creates_the_first_admin_once_and_interrupts_crashed_sessions(tmp_path):
    db_path, port = tmp_path / "console.db", free_port()
    sid = _running_session(db_path)
    env = {**os.environ, "REHAB_ADMIN_PASSWORD": "first admin password"}
    first = _serve(db_path, port, env)
    try:
        login = _wait_for_login(f"http://127.0.0.1:{port}", "first admin password", first)
        assert login.status_code == 200 and login.json()["role"] == "admin"
    finally:
        out = _stop(first)
    assert "first admin password" not in out
    db = Storage(db_path).connect()
    assert sessions.get_session(db, sid)["status"] == "interrupted"

    env.pop("REHAB_ADMIN_PASSWORD")
    second = _serve(db_path, port, env)
    try:
        assert _wait_for_login(f"http://127.0.0.1:{port}", "first admin password",
                               second).status_code == 200
    finally:
        out = _stop(second)
    assert "one-time password" not in out and users.count_admins(db) == 1


def test_serve_prints_a_one_time_password_when_none_is_given(tmp_path):
    db_path, port = tmp_path / "console.db", free_port()
    env = {k: v for k, v in os.environ.items() if k != "REHAB_ADMIN_PASSWORD"}
    process = _serve(db_path, port, env)
    try:
        line = process.stdout.readline()
        assert "one-time password: " in line
        password = line.split("one-time password: ", 1)[1].strip()
        assert _wait_for_login(f"http://127.0.0.1:{port}", password, process).status_code == 200
    finally:
        _stop(process)
