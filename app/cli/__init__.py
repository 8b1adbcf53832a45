"""The ``rehab`` command line: one module per area registers its commands here.

Every command prints a human-readable result, or one JSON object with ``--json``. A bad argument
exits 2 with one line naming it; a domain error (:class:`app.exceptions.ConsoleError`) too.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from app.cli.command import Result, Parser, add_command
from app.exceptions import ConsoleError

__all__ = ["Result", "add_command", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    # Each module defines ``register(commands)``; add a module here to add its commands.
    from app.cli import (accuracy, bench, database, fhir_clients, kinematics, mocap, planning,
                         report, server, simulate, twin)
    parser = Parser(prog="rehab", description="The open clinician console for upper-limb "
                                               "rehabilitation exoskeletons.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (kinematics, bench, accuracy, planning, twin, server, database, simulate,
                   report, fhir_clients, mocap):
        module.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:       # argparse: --help (0) or a bad argument (2, one line)
        return int(stop.code or 0)
    try:
        result = args.run(args)
    except ConsoleError as exc:
        print(f"rehab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    try:
        print(json.dumps(result.data) if args.json else result.text, flush=True)
    except BrokenPipeError:          # `rehab … | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141                   # 128 + SIGPIPE, as a shell reports it
    return 0
