"""The ``holefill`` command: one subcommand per stage, each provided by its package.

Stage packages register subcommands under the entry-point group ``holefill.commands``; each
entry point names a class implementing :class:`Command`. The contract below lists every
subcommand so ``holefill --help`` shows all of them; one whose package is not installed (or
not built yet) exits 3 with "not implemented yet" and never fakes a result.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib.metadata import EntryPoint, entry_points
from typing import Protocol, runtime_checkable

from holefill import __version__
from holefill.errors import HolefillError

__all__ = ["COMMANDS", "Command", "main"]

ENTRY_POINT_GROUP = "holefill.commands"
EXIT_ERROR = 2
EXIT_NOT_IMPLEMENTED = 3

#: The subcommand contract: name and one-line help, in pipeline order.
COMMANDS: tuple[tuple[str, str], ...] = (
    ("scene", "build a building scene, simulate a TLS survey and record the truth holes"),
    ("detect", "find the boundary loops of holes in a point cloud"),
    ("plan", "plan viewpoint clusters that scan each hole"),
    ("solve", "order one viewpoint per cluster into the shortest tour (GTSP)"),
    ("gtsp", "solve a GTSP-LIB / TSPLIB instance file"),
    ("fly", "fly a tour against the SITL or an autopilot and record the scans to MCAP"),
    ("replay", "play an MCAP recording back onto its ROS topics"),
    ("evaluate", "measure how much of every hole a recording filled"),
    ("demo", "run the whole chain on the embedded default scene"),
    ("launch", "start the node graph as separate processes"),
)


@runtime_checkable
class Command(Protocol):
    """A subcommand: fills its argument parser, then runs and returns an exit code."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare this subcommand's arguments on ``parser``."""

    def run(self, args: argparse.Namespace) -> int:
        """Carry the subcommand out; raise a :class:`HolefillError` for bad input."""


def _registered() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def _load(entry_point: EntryPoint | None) -> Command | None:
    """Instantiate a registered command, or ``None`` when its module does not exist yet."""
    if entry_point is None:
        return None
    try:
        factory = entry_point.load()
    except ModuleNotFoundError as exc:
        module = entry_point.value.split(":", 1)[0]
        if exc.name is not None and module.startswith(exc.name):
            return None
        raise
    except AttributeError:
        return None
    command = factory()
    if not isinstance(command, Command):
        raise TypeError(f"{entry_point.value} does not implement holefill.cli.Command")
    return command


def build_parser(selected: str | None = None) -> tuple[argparse.ArgumentParser, Command | None]:
    """The top-level parser, with the arguments of the ``selected`` subcommand only.

    Only the selected command's plugin is imported, so ``holefill --help`` and every
    subcommand start without loading the other stages' libraries.
    """
    parser = argparse.ArgumentParser(
        prog="holefill",
        description="Find the holes in a building scan, plan and fly a drone to fill them, "
        "and measure what was filled.",
    )
    parser.add_argument("--version", action="version", version=f"holefill {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    command: Command | None = None
    for name, help_text in COMMANDS:
        sub_parser = sub.add_parser(name, help=help_text, description=help_text)
        loaded = _load(_registered().get(name)) if name == selected else None
        if loaded is None:
            sub_parser.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        else:
            loaded.add_arguments(sub_parser)
            command = loaded
    return parser, command


def _selected_command(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line (the first word that is not an option)."""
    names = {name for name, _ in COMMANDS}
    for word in argv:
        if not word.startswith("-"):
            return word if word in names else None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``holefill`` console script."""
    words = list(sys.argv[1:] if argv is None else argv)
    parser, command = build_parser(_selected_command(words))
    args = parser.parse_args(words)
    if command is None:
        print(f"holefill {args.command}: not implemented yet", file=sys.stderr)
        return EXIT_NOT_IMPLEMENTED
    try:
        return int(command.run(args))
    except HolefillError as exc:
        print(f"holefill {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"holefill {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
