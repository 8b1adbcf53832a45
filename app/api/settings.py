"""The console's settings: built once (CLI flags, environment) and passed to ``create_app``."""

from __future__ import annotations

import os
import socket
from pathlib import Path

from pydantic import BaseModel, Field, field_validator, model_validator

STATION_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"


def default_data_dir() -> Path:
    """``$REHAB_DATA_DIR``, else ``~/.local/share/rehab-console``."""
    env = os.environ.get("REHAB_DATA_DIR")
    return Path(env) if env else Path.home() / ".local" / "share" / "rehab-console"


def db_target(value: str | Path) -> Path | str:
    """A database: a PostgreSQL URL (``postgresql://user@host:port/dbname``) as given, else a
    SQLite file path."""
    text = str(value)
    return text if text.startswith(("postgresql://", "postgres://")) else Path(value)


def default_db_path() -> Path | str:
    """``$REHAB_DB`` (a file or a PostgreSQL URL), else ``console.db`` in the data directory."""
    env = os.environ.get("REHAB_DB")
    return db_target(env) if env else default_data_dir() / "console.db"


def default_station() -> str:
    """``$REHAB_STATION``, else this machine's host name."""
    return os.environ.get("REHAB_STATION") or socket.gethostname() or "console"


class Settings(BaseModel):
    """Everything configurable, with its default. Library code takes explicit arguments."""

    db_path: Path | str = Field(default_factory=default_db_path, description=(
        "the SQLite file, or a PostgreSQL URL shared by several consoles"))
    station: str = Field(default_factory=default_station, pattern=STATION_PATTERN, description=(
        "this console's station id: stored with its sessions and audit rows; only this "
        "station controls the motion of its sessions"))
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    viewer_port: int = Field(8080, ge=1, le=65535)
    driver: str = Field("twin", pattern="^(twin|canopen)$")
    can_interface: str = Field("virtual", pattern="^(virtual|socketcan)$")
    can_channel: str = "rehab0"
    session_idle_timeout_s: float = Field(1800.0, gt=0)
    record_rate_hz: float = Field(100.0, gt=0, le=1000)
    control_rate_hz: float = Field(1000.0, gt=0, le=4000)
    # The server beats from a Python thread; work that holds the GIL in C (matplotlib's renderer,
    # a large JSON encode) can stall it for a few hundred ms under load. A dead server is seen at
    # once (the command pipe closes); the heartbeat covers a live but hung one.
    heartbeat_timeout_s: float = Field(1.0, gt=0, le=5)
    # A controller process that dies is replaced up to this many times (it comes up stopped,
    # needing the explicit resume); 0: never, stops answer 503 until the console restarts.
    controller_restarts: int = Field(3, ge=0, le=100)
    sample_exports_max: int = Field(4, ge=1, le=64, description=(
        "sample downloads encoded at once, each in its own process; more wait their turn"))
    report_workers: int = Field(1, ge=1, le=8, description=(
        "processes that draw report PDFs (at nice +10), off the server's event loop and GIL"))
    report_render_on_finish: bool = Field(True, description=(
        "draw and store each session's report as soon as it finishes (queued), and at start-up "
        "those of finished sessions that have none"))
    report_render_attempts: int = Field(3, ge=1, le=10, description=(
        "tries per report before it is given up (failures are retried after 1 s, doubling)"))
    start_viewer: bool = True
    start_controller: bool = True
    secure_cookies: bool = False
    login_free_attempts_per_user: int = Field(3, ge=1, le=100)
    login_free_attempts_per_address: int = Field(10, ge=1, le=1000)
    login_backoff_base_s: float = Field(1.0, gt=0, le=60)
    login_backoff_max_s: float = Field(900.0, gt=0, le=86400)
    web_dir: Path | None = None
    fhir_push_url: str | None = Field(None, pattern="^https?://", description=(
        "base URL of a hospital FHIR server that POST /sessions/{sid}/fhir-push sends to"))
    fhir_push_on_finish: bool = Field(False, description=(
        "push every session to fhir_push_url as soon as it finishes"))
    fhir_push_attempts: int = Field(4, ge=1, le=10)
    fhir_push_backoff_s: float = Field(0.5, ge=0, le=30)
    fhir_push_timeout_s: float = Field(10.0, gt=0, le=120)
    fhir_access_token_lifetime_s: float = Field(300.0, gt=0, le=3600, description=(
        "how long a SMART backend-services access token from POST /fhir/token is good for"))
    fhir_export_expiry_s: float = Field(3600.0, gt=0, le=7 * 86400, description=(
        "how long the NDJSON files of a finished Bulk Data export are kept, then deleted"))
    fhir_export_dir: Path | None = Field(None, description=(
        "where Bulk Data exports are written; default: fhir-exports beside the database"))

    @field_validator("db_path", mode="before")
    @classmethod
    def _db_target(cls, value):
        return db_target(value)

    @model_validator(mode="after")
    def _push_needs_a_server(self) -> Settings:
        if self.fhir_push_on_finish and not self.fhir_push_url:
            raise ValueError("fhir_push_on_finish needs fhir_push_url, the FHIR server's base URL")
        return self
