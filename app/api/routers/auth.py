"""``/auth``: log in (the one route that answers without credentials), log out, who am I."""

from __future__ import annotations

import logging
import time

from fastapi import APIRouter, HTTPException, Request, Response

from app.api.context import Db, audit, in_thread
from app.accounts.passwords import verify_password
from app.api.responses import json_response
from app.api.schemas.users import LoginIn, LoginOut, MeOut
from app.api.security import COOKIE_NAME, Authenticated, Principal, ROLE_SCOPES, start_web_session
from app.storage import write_transaction
from app.storage import users as store

log = logging.getLogger(__name__)
router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=LoginOut, summary="Log in: sets the session cookie",
             responses={401: {"description": "wrong username or password"},
                        429: {"description": "too many failures: wait Retry-After seconds"}})
async def login(body: LoginIn, request: Request, db: Db):
    throttle, settings = request.app.state.login_throttle, request.app.state.settings
    address = request.client.host if request.client else "unknown"
    wait = throttle.retry_after_s(body.username, address)
    if wait:
        raise HTTPException(429, f"too many failed log-ins; try again in {wait} s",
                            headers={"Retry-After": str(wait)})
    user = store.user_for_login(db, body.username)
    ok = await in_thread(verify_password, user and user["password_hash"], body.password)
    if not ok or user["disabled"]:
        throttle.failed(body.username, address)
        log.warning("failed log-in for %r from %s", body.username, address)
        with write_transaction(db):
            audit(request, db, Principal("anonymous", body.username, None, frozenset()),
                  "auth.login_failed", after={"username": body.username, "address": address})
        raise HTTPException(401, "wrong username or password")
    throttle.succeeded(body.username)
    with write_transaction(db):
        store.end_idle_web_sessions(db, older_than_unix=time.time()
                                    - settings.session_idle_timeout_s)
        cookie, csrf = start_web_session(db, user)
        principal = Principal("user", user["username"], user["role"], ROLE_SCOPES[user["role"]],
                              user_id=user["id"])
        audit(request, db, principal, "auth.login", after={"address": address})
    response = json_response({"csrf_token": csrf, "username": user["username"],
                              "role": user["role"],
                              "idle_timeout_s": settings.session_idle_timeout_s})
    response.set_cookie(COOKIE_NAME, cookie, httponly=True, samesite="strict",
                        secure=settings.secure_cookies, path="/")
    return response


@router.post("/logout", status_code=204, summary="End the cookie session (tokens: no effect)")
async def logout(request: Request, db: Db, principal: Authenticated):
    response = Response(status_code=204)
    if principal.web_session_id is not None:
        with write_transaction(db):
            store.end_web_session(db, principal.web_session_id)
            audit(request, db, principal, "auth.logout")
        response.delete_cookie(COOKIE_NAME, path="/", httponly=True, samesite="strict",
                               secure=request.app.state.settings.secure_cookies)
    return response


@router.get("/me", response_model=MeOut, summary="Who the credentials belong to")
async def me(principal: Authenticated):
    return json_response({"kind": principal.kind, "name": principal.name,
                          "role": principal.role, "scopes": sorted(principal.scopes)})
