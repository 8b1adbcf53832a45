"""What every ``rehab`` command is made of: its :class:`Result` and :func:`add_command`."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any
from collections.abc import Callable


@dataclass(frozen=True)
class Result:
    """What a command produced: ``text`` for people, ``data`` for ``--json``."""

    text: str
    data: dict[str, Any]


class Parser(argparse.ArgumentParser):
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
