"""The ``chicken-traffic`` command line: one subcommand per module in :mod:`chicken_traffic.commands`.

Bad input of any kind ends in one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from typing import NoReturn

from chicken_traffic.errors import ChickenInputError

COMMANDS = ["solve", "curve", "decide", "fit", "synth", "ros-bridge", "replay", "simulate", "compare", "sweep"]
"""Modules of :mod:`chicken_traffic.commands`, in ``--help`` order; each has ``register(subparsers)``."""

EXIT_BAD_INPUT = 2


def parse_setting(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of a ``--set`` option: VALUE read as JSON (numbers, true/false, null, lists),
    else kept as text for the settings' own validation to judge."""
    key, separator, value = text.partition("=")
    if not separator or not key:
        raise ChickenInputError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: what is wrong, and where help is."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> Parser:
    parser = Parser(prog="chicken-traffic", description="Sequential Chicken for automated vehicles and pedestrians.")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for name in COMMANDS:
        importlib.import_module(f"chicken_traffic.commands.{name.replace('-', '_')}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args) or 0
    except ChickenInputError as exc:
        print(f"chicken-traffic {args.command}: error: {exc}", file=sys.stderr)
    except OSError as exc:  # unreadable input, unwritable output
        print(f"chicken-traffic {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
