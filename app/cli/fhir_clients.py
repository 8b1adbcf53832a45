"""``rehab fhir-clients add|list|revoke``: SMART backend-services clients of the FHIR facade."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.cli.command import Result, add_command
from app.exceptions import InvalidInput


def register(commands) -> None:
    clients = commands.add_parser("fhir-clients", help="manage SMART backend-services clients "
                                  "of /fhir", description="manage SMART backend-services "
                                  "clients of /fhir")
    client_commands = clients.add_subparsers(dest="fhir_clients_command", required=True,
                                             metavar="COMMAND")
    add = add_command(client_commands, "add", help="register a client; prints its client_id "
                      "alone", run=_add)
    add.add_argument("name", help="what the client is, e.g. analytics")
    keys = add.add_mutually_exclusive_group(required=True)
    keys.add_argument("--public-key", type=Path, metavar="FILE",
                      help="its public key: PEM (RSA or EC P-384), a JWK or a JWK Set")
    keys.add_argument("--jwks-url", metavar="URL", help="the https URL of its JWK Set")
    add.add_argument("--scopes", nargs="+", required=True, metavar="SCOPE",
                     help="SMART system scopes it may ask for, e.g. system/Observation.rs "
                     "system/Patient.rs (or system/*.rs)")
    _db_option(add)
    listing = add_command(client_commands, "list", help="every client", run=_list)
    _db_option(listing)
    revoke = add_command(client_commands, "revoke", help="revoke a client and end its tokens",
                         run=_revoke)
    revoke.add_argument("client_id")
    _db_option(revoke)


def _db_option(parser: argparse.ArgumentParser) -> None:
    from app.cli.server import _add_db
    _add_db(parser)


def _connect(args: argparse.Namespace):
    from app.cli.server import _storage
    return _storage(args).connect()


def _add(args: argparse.Namespace) -> Result:
    from app.accounts.credentials import command_line
    from app.fhir.service import READABLE
    from app.fhir.smart import register_client
    from app.storage import write_transaction
    public_key = None
    if args.public_key is not None:
        try:
            public_key = args.public_key.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InvalidInput("--public-key", str(args.public_key),
                               f"a readable PEM or JWK file ({exc.__class__.__name__})") from None
    actor = command_line("fhir-clients add")
    db = _connect(args)
    try:
        with write_transaction(db):
            client = register_client(db, name=args.name, scopes=args.scopes,
                                     resource_types=READABLE, created_by=actor.label,
                                     public_key=public_key, jwks_url=args.jwks_url)
            actor.record(db, "fhir_client.create", after=client)
    finally:
        db.close()
    return Result(client["client_id"], client)


def _list(args: argparse.Namespace) -> Result:
    from app.storage import fhir_clients
    db = _connect(args)
    try:
        clients = fhir_clients.list_clients(db)
    finally:
        db.close()
    lines = [f"{c['client_id']}  {c['name']}  {' '.join(c['scopes'])}"
             + ("  (revoked)" if c["revoked_at"] else "") for c in clients]
    return Result("\n".join(lines) or "no FHIR clients", {"clients": clients})


def _revoke(args: argparse.Namespace) -> Result:
    from app.accounts.credentials import command_line
    from app.storage import fhir_clients, write_transaction
    db = _connect(args)
    try:
        with write_transaction(db):
            client = fhir_clients.revoke_client(db, args.client_id)
            command_line("fhir-clients revoke").record(db, "fhir_client.revoke", after=client)
    finally:
        db.close()
    return Result(f"revoked {client['name']} ({client['client_id']})", client)
