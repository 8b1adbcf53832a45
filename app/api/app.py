"""``create_app(settings)``: the console's FastAPI application.

The lifespan migrates the database, marks sessions a crash left running as ``interrupted``
(motion never resumes by itself), and, with ``settings.start_controller``, starts the session
runtime (``app.sessions.manager.SessionManager``) and shuts it down on exit; report PDFs are
drawn in worker processes (``app.state.reports``, :mod:`app.reports.renderer`). Every route is under
``/api/v1`` and needs credentials except ``POST /api/v1/auth/login``; the OpenAPI document and
``/docs`` too. ``web/`` (the dashboard) is served at ``/`` when it has an ``index.html``.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.staticfiles import StaticFiles

from app.api.errors import install_error_handlers
from app.api.responses import ResponseCache
from app.api.schemas.common import ERROR_RESPONSES
from app.api.routers import (auth, custom_exercises, exercises, fhir, fhir_clients, patients,
                             prescriptions, reports, robots, rom, rom_proposals, sessions, users,
                             viewer)
from app.api.security import (SECURITY_SCHEMES, Reader, RequireCredentials,
                              security_requirement)
from app.api.settings import Settings
from app.api.throttle import LoginThrottle
from app.reports.renderer import ReportRenderer
from app.resources import data_dir
from app.storage import Storage, data_version
from app.storage.sessions import interrupt_running

log = logging.getLogger(__name__)
API_PREFIX = "/api/v1"
MAX_BODY_BYTES = 4 * 1024 * 1024        # a custom error-analysis motion of 20 000 samples fits
WEB_DIR = data_dir("web")


@contextlib.asynccontextmanager
async def _lifespan(app: FastAPI):
    settings, storage = app.state.settings, app.state.storage
    applied = storage.migrate()
    if applied:
        log.info("database %s: applied %s", storage.display, ", ".join(applied))
    db = storage.connect()
    try:
        interrupted = interrupt_running(db, station=settings.station)
    finally:
        db.close()
    if interrupted:
        log.warning("sessions %s were left running and are now interrupted", interrupted)
    app.state.reports = ReportRenderer(storage.path, workers=settings.report_workers,
                                       attempts=settings.report_render_attempts)
    app.state.sessions = None
    if settings.start_controller:
        from app.sessions.manager import SessionManager, ahead_of_ordinary_work
        ahead_of_ordinary_work()           # this is the event loop's thread: stops are served here
        app.state.sessions = SessionManager(settings=settings, storage=storage)
        app.state.sessions.start()
        _render_reports_at_the_end(app)
    app.state.viewer = None
    if settings.start_viewer:              # the live 3D view (app/viewer): a subscriber only
        from app.viewer import start_viewer
        app.state.viewer = start_viewer(storage=storage, host=settings.host,
                                        port=settings.viewer_port, sessions=app.state.sessions)
    notices = (asyncio.create_task(_read_change_notices(storage))
               if storage.engine == "postgresql" else None)
    gc.collect()
    gc.freeze()            # start-up objects leave the collector's work: shorter pauses under load
    try:
        yield
    finally:
        if notices is not None:
            notices.cancel()
        if app.state.viewer is not None:
            app.state.viewer.stop()
        if app.state.sessions is not None:
            app.state.sessions.shutdown()
        app.state.reports.close()
        storage.close()


async def _read_change_notices(storage, every_s: float = 1.0) -> None:
    """PostgreSQL: the event loop's connection reads its change notices every ``every_s`` even
    when no request comes (:mod:`app.storage.change_notices`). Notices a listener leaves unread
    pile up in the server's notification queue, shared by every station, and a full queue fails
    every other station's commits; read, they cost nothing. Reading also proves the link."""
    while True:
        await asyncio.sleep(every_s)
        try:
            data_version(storage.thread_db())
        except Exception as exc:       # noqa: BLE001 - the next request reconnects and says why
            log.warning("reading the change notices failed: %s", exc)


def _render_reports_at_the_end(app: FastAPI) -> None:
    """Report PDFs in the report workers: every session's as it ends (and those a stopped
    console left undrawn), and a push's (:mod:`app.reports.renderer`)."""
    sessions, reports = app.state.sessions, app.state.reports
    if sessions.pusher is not None:
        sessions.pusher.pdf_of = reports.pdf
    if app.state.settings.report_render_on_finish:
        sessions.add_listener(reports.listener)
        db = app.state.storage.connect()
        try:
            queued = reports.backfill(db)
        finally:
            db.close()
        if queued:
            log.info("reports of sessions %s queued (finished without one)", queued)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    app = FastAPI(title="Rehab console", version="1", lifespan=_lifespan, openapi_url=None,
                  max_body_size=MAX_BODY_BYTES,
                  docs_url=None, redoc_url=None,
                  description="The clinician console's REST API. Log in with POST "
                              "/api/v1/auth/login (cookie + X-CSRF-Token on writes) or send "
                              "Authorization: Bearer TOKEN.")
    app.state.settings = settings
    app.state.storage = Storage(settings.db_path)
    app.state.login_throttle = LoginThrottle(
        free_per_user=settings.login_free_attempts_per_user,
        free_per_address=settings.login_free_attempts_per_address,
        base_s=settings.login_backoff_base_s, max_s=settings.login_backoff_max_s)
    app.state.patient_lists = ResponseCache()
    app.state.tokens = ResponseCache()            # active bearer tokens, on PostgreSQL
    install_error_handlers(app)
    app.add_middleware(RequireCredentials)
    for module in (patients, rom, rom_proposals, prescriptions, robots, exercises, custom_exercises, auth,
                   users, fhir_clients, sessions, reports, viewer):   # reports: exports, push
        app.include_router(module.router, prefix=API_PREFIX, responses=ERROR_RESPONSES)
    app.include_router(fhir.router)                                    # the /fhir facade
    app.openapi = lambda: _openapi(app)
    _add_docs(app)
    web_dir = settings.web_dir or WEB_DIR
    if (web_dir / "index.html").is_file():
        app.mount("/", StaticFiles(directory=web_dir, html=True), name="web")
    return app


def _openapi(app: FastAPI) -> dict:
    """The OpenAPI document, with the security schemes on every operation but log-in."""
    if app.openapi_schema is None:
        document = get_openapi(title=app.title, version=app.version,
                               description=app.description, routes=app.routes)
        document.setdefault("components", {})["securitySchemes"] = SECURITY_SCHEMES
        for path, operations in document["paths"].items():
            for method, operation in operations.items():
                if path != f"{API_PREFIX}/auth/login":     # motion routes declare their own
                    operation.setdefault("security", security_requirement(method))
        app.openapi_schema = document
    return app.openapi_schema


def _add_docs(app: FastAPI) -> None:
    """The OpenAPI document and its browser view, for authenticated callers only."""

    @app.get("/openapi.json", include_in_schema=False)
    async def openapi(principal: Reader) -> dict:
        return app.openapi()

    @app.get("/docs", include_in_schema=False)
    async def docs(principal: Reader):
        return get_swagger_ui_html(openapi_url="/openapi.json", title="Rehab console API")
