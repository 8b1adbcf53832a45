"""Administration: users, API tokens and the console's settings (the admin role only)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from app.accounts import credentials
from app.api.context import Db, actor, audit, in_thread
from app.accounts.passwords import hash_password
from app.api.responses import json_response
from app.api.schemas.common import PathId
from app.api.schemas.users import (TokenCreate, TokenCreated, TokenList, TokenOut, UserCreate,
                                   UserList, UserOut, UserUpdate)
from app.api.security import Admin
from app.exceptions import InvalidInput
from app.storage import write_transaction
from app.storage import users as store

router = APIRouter(tags=["administration"])
UserId = PathId("user")
TokenId = PathId("token")


@router.get("/users", response_model=UserList, summary="Every user")
async def list_users(db: Db, principal: Admin):
    return json_response({"users": store.list_users(db)})


@router.post("/users", status_code=201, response_model=UserOut, summary="Add a user")
async def create_user(body: UserCreate, request: Request, db: Db, principal: Admin):
    # in a worker thread on its own connection: argon2 must not hold up the event loop
    user = await in_thread(lambda: credentials.create_user(
        request.app.state.storage.thread_db(), username=body.username, password=body.password,
        role=body.role, actor=actor(request, principal)))
    return json_response(user, 201)


@router.patch("/users/{uid}", response_model=UserOut,
              summary="Change a user's role, password or disabled flag")
async def update_user(uid: UserId, body: UserUpdate, request: Request, db: Db,
                      principal: Admin):
    fields = {k: v for k, v in body.model_dump(exclude_unset=True).items() if v is not None}
    if "password" in fields:
        fields["password_hash"] = await in_thread(hash_password, fields.pop("password"))
    with write_transaction(db):
        before = store.require_user(db, uid)
        demoted = fields.get("role", before["role"]) != "admin" or fields.get("disabled")
        if before["role"] == "admin" and not before["disabled"] and demoted \
                and store.count_admins(db) <= 1:
            raise InvalidInput("role", fields.get("role", before["role"]),
                               "another enabled admin must remain: add one before demoting or "
                               "disabling the last")
        after = store.update_user(db, uid, **fields)
        audit(request, db, principal, "user.update", before=before,
              after={**after, "new_credentials": "password_hash" in fields})
    return json_response(after)


@router.get("/tokens", response_model=TokenList, summary="Every API token (never the secret)")
async def list_tokens(db: Db, principal: Admin):
    return json_response({"tokens": store.list_tokens(db)})


@router.post("/tokens", status_code=201, response_model=TokenCreated,
             summary="Issue an API token: the only time its secret is shown")
async def create_token(body: TokenCreate, request: Request, db: Db, principal: Admin):
    issued = credentials.issue_token(db, name=body.name, scopes=body.scopes,
                                     actor=actor(request, principal))
    return json_response(issued, 201)


@router.delete("/tokens/{tid}", response_model=TokenOut, summary="Revoke an API token")
async def revoke_token(tid: TokenId, request: Request, db: Db, principal: Admin):
    with write_transaction(db):
        before = store.get_token(db, tid)
        after = store.revoke_token(db, tid)
        audit(request, db, principal, "token.revoke", before=before, after=after)
    request.app.state.tokens.invalidate()     # at once here, whatever the notices (PostgreSQL)
    return json_response(after)


@router.get("/settings", summary="The console's settings")
async def get_settings(request: Request, principal: Admin) -> dict:
    return request.app.state.settings.model_dump(mode="json")
