"""Log-in, the session cookie, CSRF on cookie-authenticated writes, bearer tokens, idle expiry."""

import time

import httpx

from app.accounts.passwords import secret_hash
from tests.api_server import PASSWORD, login

PATIENT = {"name": "Csrf Test", "side": "left"}


def _set_last_seen(db, client, when_unix):
    """Age this client's session only (the shared clients keep theirs)."""
    db.execute("UPDATE web_sessions SET last_seen_unix = ? WHERE cookie_hash = ?",
               (when_unix, secret_hash(client.cookies["rehab_session"])))


def _patient(mrn):
    return {**PATIENT, "mrn": mrn}


def test_login_sets_an_httponly_strict_cookie_and_answers_the_csrf_token(api_server):
    reply = httpx.post(api_server.url + "/api/v1/auth/login",
                       json={"username": "clinician", "password": PASSWORD})
    assert reply.status_code == 200
    body = reply.json()
    assert body["role"] == "clinician" and len(body["csrf_token"]) >= 32
    cookie = reply.headers["set-cookie"].lower()
    assert "rehab_session=" in cookie and "httponly" in cookie and "samesite=strict" in cookie
    assert "secure" not in cookie                           # settings.secure_cookies is off
    assert body["csrf_token"] not in reply.headers["set-cookie"]


def test_a_cookie_write_needs_the_sessions_csrf_token(api_server):
    client = login(api_server.url, "clinician")
    token = client.headers.pop("X-CSRF-Token")
    missing = client.post("/api/v1/patients", json=_patient("CSRF-1"))
    wrong = client.post("/api/v1/patients", json=_patient("CSRF-1"),
                        headers={"X-CSRF-Token": token[:-1] + ("A" if token[-1] != "A" else "B")})
    right = client.post("/api/v1/patients", json=_patient("CSRF-1"),
                        headers={"X-CSRF-Token": token})
    assert (missing.status_code, wrong.status_code, right.status_code) == (403, 403, 201)
    assert "X-CSRF-Token" in missing.json()["detail"]


def test_a_cookie_read_needs_no_csrf_token(api_server):
    client = login(api_server.url, "viewer")
    client.headers.pop("X-CSRF-Token")
    assert client.get("/api/v1/patients").status_code == 200


def test_bearer_requests_need_no_csrf_token(api):
    reply = api["write_token"].post("/api/v1/patients", json=_patient("CSRF-BEARER"))
    assert reply.status_code == 201


def test_a_csrf_token_of_another_session_does_not_pass(api_server):
    first, second = login(api_server.url, "clinician"), login(api_server.url, "clinician")
    first.headers["X-CSRF-Token"] = second.headers["X-CSRF-Token"]
    assert first.post("/api/v1/patients", json=_patient("CSRF-X")).status_code == 403


def test_wrong_password_unknown_user_and_bad_tokens_are_401(api_server):
    url = api_server.url
    for username in ("clinician", "nobody"):
        reply = httpx.post(url + "/api/v1/auth/login",
                           json={"username": username, "password": "wrong password!"})
        assert reply.status_code == 401 and "set-cookie" not in reply.headers
    for headers in ({"Authorization": "Bearer rehab_forged"}, {"Authorization": "Basic eDp5"},
                    {"Cookie": "rehab_session=forged"}):
        assert httpx.get(url + "/api/v1/patients", headers=headers).status_code == 401


def test_logout_ends_the_session(api_server):
    client = login(api_server.url, "viewer")
    assert client.get("/api/v1/auth/me").json()["name"] == "viewer"
    assert client.post("/api/v1/auth/logout").status_code == 204
    client.cookies.clear()
    assert client.get("/api/v1/auth/me").status_code == 401


def test_the_old_cookie_is_dead_after_logout(api_server):
    client = login(api_server.url, "viewer")
    cookie = client.cookies["rehab_session"]
    client.post("/api/v1/auth/logout")
    replay = httpx.get(api_server.url + "/api/v1/auth/me", cookies={"rehab_session": cookie})
    assert replay.status_code == 401


def test_a_session_expires_after_the_idle_timeout(api_server):
    client = login(api_server.url, "viewer")
    assert client.get("/api/v1/patients").status_code == 200
    idle = api_server.settings.session_idle_timeout_s + 1
    db = api_server.storage.connect()
    _set_last_seen(db, client, time.time() - idle)
    expired = client.get("/api/v1/patients")
    assert expired.status_code == 401 and "expired" in expired.json()["detail"]


def test_requests_keep_a_session_alive(api_server):
    client = login(api_server.url, "viewer")
    db = api_server.storage.connect()
    almost = api_server.settings.session_idle_timeout_s - 5
    _set_last_seen(db, client, time.time() - almost)
    assert client.get("/api/v1/patients").status_code == 200
    seen = db.execute("SELECT last_seen_unix FROM web_sessions WHERE cookie_hash = ?",
                      (secret_hash(client.cookies["rehab_session"]),)).fetchone()[0]
    assert time.time() - seen < 5


def test_me_names_the_principal_and_its_scopes(api):
    assert api["write_token"].get("/api/v1/auth/me").json() == {
        "kind": "token", "name": "write_token", "role": None, "scopes": ["read", "write"]}
    assert api["admin"].get("/api/v1/auth/me").json()["scopes"] == ["admin", "fhir", "read",
                                                                    "write"]


def test_a_disabled_user_can_no_longer_log_in(api):
    admin = api["admin"]
    user = admin.post("/api/v1/users", json={"username": "leaver", "password": PASSWORD,
                                             "role": "viewer"}).json()
    leaver = login(str(admin.base_url).rstrip("/"), "leaver")
    assert admin.patch(f"/api/v1/users/{user['id']}", json={"disabled": True}).status_code == 200
    assert leaver.get("/api/v1/patients").status_code == 401
    again = httpx.post(str(admin.base_url) + "/api/v1/auth/login",
                       json={"username": "leaver", "password": PASSWORD})
    assert again.status_code == 401


def test_a_revoked_token_is_refused_on_its_very_next_request(api):
    """The token lookup may be cached (PostgreSQL): a revocation still counts at once."""
    issued = api["admin"].post("/api/v1/tokens", json={"name": "short-lived",
                                                        "scopes": ["read"]})
    assert issued.status_code == 201, issued.text
    headers = {"Authorization": f"Bearer {issued.json()['token']}"}
    url = str(api["admin"].base_url)
    for _ in range(3):                                   # warm any cache
        assert httpx.get(url + "/api/v1/patients", headers=headers).status_code == 200
    assert api["admin"].delete(f"/api/v1/tokens/{issued.json()['id']}").status_code == 200
    assert httpx.get(url + "/api/v1/patients", headers=headers).status_code == 401
