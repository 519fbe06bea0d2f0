"""The ``imuguard`` command line. ``imuguard --help`` lists the subcommands.

One module per subcommand (:mod:`.demo`, :mod:`.simulate`, :mod:`.calibrate`, :mod:`.campaign`,
:mod:`.reproduce`, :mod:`.replay`), each with the same small contract: ``NAME``, ``HELP`` and
``DESCRIPTION``; ``arguments(parser)`` adds its options; ``run(args, parser)`` returns the
exit status and reports bad usage through ``parser.error`` (one line, exit status 2). The
parser is built here and dispatches by ``set_defaults(func=run)``. The shared argument types are in :mod:`.args`.
"""

from __future__ import annotations

import argparse
from typing import List, Optional

from .. import __version__
from . import calibrate, campaign, demo, export_c, replay, reproduce, simulate, vehicle
from .args import Parser

#: The subcommands, in the order of ``imuguard --help``.
COMMANDS = (demo, simulate, calibrate, campaign, reproduce, replay, vehicle, export_c)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="imuguard",
        description="Sensor-attack detection and IMU-free flight recovery for small drones "
        "(after Tu et al., Flight Recovery of MAVs with Compromised IMU). Units SI, frames NED/FRD.",
    )
    p.add_argument("--version", action="version", version=f"imuguard {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=Parser, metavar="COMMAND")
    for command in COMMANDS:
        c = sub.add_parser(command.NAME, help=command.HELP, description=command.DESCRIPTION)
        command.arguments(c)
        c.set_defaults(func=command.run)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    return args.func(args, parser)


__all__ = ["build_parser", "main"]
