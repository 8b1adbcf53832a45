"""``rehab serve``, ``rehab users add`` and ``rehab tokens add``: the console and its accounts."""

from __future__ import annotations

import argparse
import getpass
import os
import sys

from app.cli.command import Result, add_command
from app.exceptions import InvalidInput

ADMIN_PASSWORD_ENV = "REHAB_ADMIN_PASSWORD"
FIRST_ADMIN = "admin"


def register(commands) -> None:
    serve = add_command(commands, "serve", help="start the console (REST API, dashboard, "
                        "session runtime) on a local database", run=_serve)
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on")
    serve.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    serve.add_argument("--viewer-port", type=int, default=8080,
                       help="port of the live 3D view (default 8080)")
    serve.add_argument("--driver", choices=("twin", "canopen"), default="twin",
                       help="what moves: the digital twin (default) or the CANopen drives")
    serve.add_argument("--can-interface", choices=("virtual", "socketcan"), default="virtual",
                       help="with --driver canopen: socketcan (the drives on a real or vcan "
                       "bus) or virtual (simulated CiA 402 drives in the console; default)")
    serve.add_argument("--can-channel", default="rehab0", metavar="CHANNEL",
                       help="with --driver canopen: the CAN channel, e.g. can0 or vcan0")
    serve.add_argument("--fhir-push-url", type=_http_url, default=None, metavar="URL",
                       help="base URL of the hospital's FHIR server that sessions are pushed "
                       "to (POST /api/v1/sessions/{sid}/fhir-push)")
    serve.add_argument("--fhir-push-on-finish", action="store_true",
                       help="push every session to --fhir-push-url as soon as it finishes")
    serve.add_argument("--station", type=_station, default=None, metavar="NAME",
                       help="this console's station id, stored with its sessions and audit "
                       "rows (default $REHAB_STATION, else the host name)")
    _add_db(serve)

    users = commands.add_parser("users", help="manage console users",
                                description="manage console users")
    user_commands = users.add_subparsers(dest="users_command", required=True, metavar="COMMAND")
    add_user = add_command(user_commands, "add", help="add a user; the password is read from "
                           "standard input", run=_add_user)
    add_user.add_argument("name", help="user name")
    add_user.add_argument("--role", required=True, choices=("admin", "clinician", "viewer"))
    _add_db(add_user)

    tokens = commands.add_parser("tokens", help="manage API tokens for hospital systems",
                                 description="manage API tokens for hospital systems")
    token_commands = tokens.add_subparsers(dest="tokens_command", required=True,
                                           metavar="COMMAND")
    add_token = add_command(token_commands, "add", help="issue a bearer token; prints it alone",
                            run=_add_token)
    add_token.add_argument("name", help="what the token is for, e.g. ehr")
    add_token.add_argument("--scopes", nargs="+", default=["read"],
                           choices=("read", "write", "fhir"), metavar="S",
                           help="read (default), write, fhir")
    _add_db(add_token)


def _add_db(parser: argparse.ArgumentParser) -> None:
    from app.api.settings import db_target, default_db_path
    parser.add_argument("--db", type=db_target, default=None, metavar="PATH",
                        help="database: a SQLite file, or postgresql://user@host:port/dbname "
                        f"shared by several stations (default $REHAB_DB, else "
                        f"{default_db_path()})")


def _storage(args: argparse.Namespace):
    from app.api.settings import default_db_path
    from app.storage import Storage
    storage = Storage(args.db or default_db_path())
    storage.migrate()
    return storage


def ensure_first_admin(storage, environ=os.environ) -> str | None:
    """With no enabled admin, create ``admin`` with ``$REHAB_ADMIN_PASSWORD`` or a new one-time
    password; returns the password it generated (None if none was needed or it came from the
    environment)."""
    from app.accounts.credentials import command_line, create_user
    from app.accounts.passwords import new_one_time_password
    from app.storage import users
    db = storage.connect()
    try:
        if users.count_admins(db):
            return None
        given = environ.get(ADMIN_PASSWORD_ENV)
        password = given or new_one_time_password()
        if users.user_for_login(db, FIRST_ADMIN) is not None:
            raise InvalidInput("users", FIRST_ADMIN, "no enabled admin exists and the name "
                               "'admin' is taken: add one with rehab users add NAME --role admin")
        create_user(db, username=FIRST_ADMIN, password=password, role="admin",
                    actor=command_line("serve"))
        return None if given else password
    finally:
        db.close()


def _serve(args: argparse.Namespace) -> Result:
    import uvicorn

    from app.api.app import create_app
    from app.api.settings import Settings, default_db_path, default_station
    if args.fhir_push_on_finish and not args.fhir_push_url:
        raise InvalidInput("--fhir-push-on-finish", True, "with --fhir-push-url URL, the FHIR "
                           "server to push to")
    settings = Settings(db_path=args.db or default_db_path(), host=args.host, port=args.port,
                        viewer_port=args.viewer_port, driver=args.driver,
                        can_interface=args.can_interface, can_channel=args.can_channel,
                        fhir_push_url=args.fhir_push_url,
                        fhir_push_on_finish=args.fhir_push_on_finish,
                        station=args.station or default_station())
    storage = _storage(args)
    password = ensure_first_admin(storage)
    if password:
        print(f"first admin created: user '{FIRST_ADMIN}', one-time password: {password}\n"
              "(shown once; change it with PATCH /api/v1/users/{id})", flush=True)
    print(f"rehab console on http://{args.host}:{args.port} (database {storage.display}, "
          f"station {settings.station})",
          flush=True)
    uvicorn.run(create_app(settings), host=args.host, port=args.port, access_log=False,
                log_level="info")
    return Result("console stopped", {"stopped": True})


def _station(value: str) -> str:
    import re

    from app.api.settings import STATION_PATTERN
    if not re.match(STATION_PATTERN, value):
        raise argparse.ArgumentTypeError(f"got {value!r}; allowed: 1 to 64 letters, digits, "
                                         "'.', '_' or '-', starting with a letter or digit")
    return value


def _http_url(value: str) -> str:
    if not value.startswith(("http://", "https://")) or len(value) < 10:
        raise argparse.ArgumentTypeError(f"got {value!r}; allowed: an http:// or https:// URL")
    return value


def _read_password() -> str:
    if sys.stdin.isatty():
        return getpass.getpass("password: ")
    return sys.stdin.readline().rstrip("\r\n")


def _add_user(args: argparse.Namespace) -> Result:
    from app.accounts.credentials import command_line, create_user
    password = _read_password()
    db = _storage(args).connect()
    try:
        user = create_user(db, username=args.name, password=password, role=args.role,
                           actor=command_line("users add"))
    finally:
        db.close()
    return Result(f"added user {user['username']} ({user['role']})", user)


def _add_token(args: argparse.Namespace) -> Result:
    from app.accounts.credentials import command_line, issue_token
    db = _storage(args).connect()
    try:
        issued = issue_token(db, name=args.name, scopes=args.scopes,
                             actor=command_line("tokens add"))
    finally:
        db.close()
    return Result(issued["token"], issued)
