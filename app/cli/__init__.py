"""The ``rehab`` command line: one module per area registers its commands here.

Every command prints a human-readable result, or one JSON object with ``--json``. A bad argument
exits 2 with one line naming it; a domain error (:class:`app.exceptions.ConsoleError`) too.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from dataclasses import dataclass
from typing import Any, Callable

from app.exceptions import ConsoleError

# Each module defines ``register(commands)``; add a module here to add its commands.
COMMAND_MODULES = (
    "app.cli.kinematics",
    "app.cli.bench",
    "app.cli.accuracy",
    "app.cli.planning",
    "app.cli.twin",
    "app.cli.server",
    "app.cli.database",
    "app.cli.simulate",
    "app.cli.report",
    "app.cli.fhir_clients",
    "app.cli.mocap",
)


@dataclass(frozen=True)
class Result:
    """What a command produced: ``text`` for people, ``data`` for ``--json``."""

    text: str
    data: dict[str, Any]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of a usage dump."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def add_command(commands, name: str, *, help: str,
                run: Callable[[argparse.Namespace], Result]) -> argparse.ArgumentParser:
    """Add a subcommand with the common ``--json`` flag; ``run`` returns a :class:`Result`."""
    parser = commands.add_parser(name, help=help, description=help)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rehab", description="The open clinician console for upper-limb "
                                               "rehabilitation exoskeletons.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        importlib.import_module(module).register(commands)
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
    print(json.dumps(result.data) if args.json else result.text)
    return 0
