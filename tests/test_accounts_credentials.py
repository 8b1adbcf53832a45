"""Creating a user and issuing a token (``app.accounts.credentials``), on both engines: the row and
its audit row are written together or not at all, and a token's secret leaves only once."""

import pytest

from app.accounts.credentials import Actor, command_line, create_user, issue_token
from app.accounts.passwords import secret_hash, verify_password
from app.exceptions import InvalidInput
from app.storage import users
from app.storage.audit import list_audit

ADMIN = Actor(kind="user", name="alice", role="admin", method="POST", path="/api/v1/users",
              station="ward-3")


def test_a_new_user_and_its_audit_row_name_the_actor(migrated_db):
    user = create_user(migrated_db, username="bob", password="a long password", role="viewer",
                       actor=ADMIN)
    assert "password_hash" not in user and user["role"] == "viewer"
    assert verify_password(users.user_for_login(migrated_db, "bob")["password_hash"],
                           "a long password")
    [row] = list_audit(migrated_db)
    assert (row["action"], row["principal_kind"], row["principal_name"], row["role"],
            row["method"], row["path"], row["station"]) == (
        "user.create", "user", "alice", "admin", "POST", "/api/v1/users", "ward-3")
    assert row["after"]["id"] == user["id"]


def test_a_refused_user_leaves_no_row_and_no_audit_row(migrated_db):
    create_user(migrated_db, username="bob", password="a long password", role="viewer",
                actor=ADMIN)
    with pytest.raises(InvalidInput, match="username"):
        create_user(migrated_db, username="bob", password="another password", role="admin",
                    actor=ADMIN)
    with pytest.raises(InvalidInput, match="password"):
        create_user(migrated_db, username="carol", password="short", role="admin", actor=ADMIN)
    assert [u["username"] for u in users.list_users(migrated_db)] == ["bob"]
    assert len(list_audit(migrated_db)) == 1


def test_a_token_shows_its_secret_once_and_stores_only_its_hash(migrated_db):
    issued = issue_token(migrated_db, name="ehr", scopes=["fhir", "read"],
                         actor=command_line("tokens add"))
    secret = issued.pop("token")
    assert secret.startswith("rehab_") and issued["created_by"] == "cli:console"
    assert issued["scopes"] == ["read", "fhir"]
    [stored] = users.list_tokens(migrated_db)
    assert stored == issued and secret not in str(stored)
    stored_hash = migrated_db.execute("SELECT token_hash FROM api_tokens").fetchone()[0]
    assert stored_hash == secret_hash(secret)
    [row] = list_audit(migrated_db)
    assert (row["action"], row["method"], row["path"], row["station"]) == (
        "token.create", "CLI", "rehab tokens add", None)
    assert secret not in str(row) and row["after"]["id"] == issued["id"]


def test_a_refused_scope_issues_no_token_and_no_audit_row(migrated_db):
    with pytest.raises(InvalidInput, match="scopes"):
        issue_token(migrated_db, name="ehr", scopes=["read", "admin"], actor=ADMIN)
    assert users.list_tokens(migrated_db) == [] and list_audit(migrated_db) == []
