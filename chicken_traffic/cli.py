"""The ``chicken-traffic`` command line: one subcommand per module in :mod:`chicken_traffic.commands`.

Bad input of any kind ends in one line on stderr and exit code 2, never a traceback; so does a missing
optional dependency, with the extra that installs it.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

import chicken_traffic
from chicken_traffic.errors import ChickenInputError

COMMANDS = ["solve", "curve", "decide", "fit", "synth", "ros-bridge", "replay", "simulate", "compare", "sweep"]
"""Modules of :mod:`chicken_traffic.commands`, in ``--help`` order; each has ``register(subparsers)``."""

EXIT_BAD_INPUT = 2
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE

OPTIONAL_MODULES = {
    "cyclonedds": "ros", "rosbags": "ros", "mcap": "ros", "mcap_ros2": "ros", "yaml": "ros",
    "libsumo": "sumo", "sumo": "sumo", "sumolib": "sumo", "traci": "sumo", "pyarrow": "sumo", "scipy": "sumo",
    "highway_env": "highway", "gymnasium": "highway",
    "dask": "dask", "distributed": "dask",
    "matplotlib": "plot", "PIL": "plot",
    "nashpy": "dev",
}
"""Top-level modules of the optional dependencies and the extra of pyproject.toml's
``[project.optional-dependencies]`` that installs each (Pillow comes with matplotlib)."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: what is wrong, and where help is."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> Parser:
    parser = Parser(prog="chicken-traffic", description="Sequential Chicken for automated vehicles and pedestrians.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {chicken_traffic.__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for name in COMMANDS:
        importlib.import_module(f"chicken_traffic.commands.{name.replace('-', '_')}").register(subparsers)
    return parser


def missing_extra_message(prog: str, exc: ModuleNotFoundError) -> str | None:
    """The one line naming the extra that installs the module ``exc`` misses; None for a module no extra
    installs (a broken installation, which deserves its traceback)."""
    module = (exc.name or "").partition(".")[0]
    extra = OPTIONAL_MODULES.get(module)
    if extra is None:
        return None
    return f"{prog}: error: {module} is not installed; install it with pip install 'chicken-traffic[{extra}]'"


def report_missing_extras(prog: str, run: Callable[[], int | None]) -> int:
    """``run()``'s exit code; a missing optional dependency is one line on stderr and exit code 2.
    The CLI's subcommands and the scripts in examples/ and benchmarks/ run through this."""
    try:
        return run() or 0
    except ModuleNotFoundError as exc:
        message = missing_extra_message(prog, exc)
        if message is None:
            raise
        print(message, file=sys.stderr)
        return EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return report_missing_extras(f"chicken-traffic {args.command}", lambda: args.func(args))
    except ChickenInputError as exc:
        print(f"chicken-traffic {args.command}: error: {exc}", file=sys.stderr)
    except BrokenPipeError:  # the reader went away (``| head``): quiet, as a command killed by SIGPIPE
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # Python's own flush at exit would fail again
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # unreadable input, unwritable output
        print(f"chicken-traffic {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
