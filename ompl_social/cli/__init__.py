"""The ``ompl-social`` command line.

Each subcommand lives in its own module of this package and exposes ``register(sub)``,
which adds an argparse sub-parser whose ``func(args) -> int`` runs it. :func:`main` turns
every :class:`~ompl_social.errors.OmplSocialError` (and bad values found by the library,
``ValueError``) into one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import logging
import sys
from collections.abc import Sequence

from ompl_social.errors import OmplSocialError
from ompl_social.ranges import Parser

__all__ = ["main", "build_parser"]

#: Subcommand modules, in the order ``--help`` lists them. A module that is missing
#: (a feature not installed) is left out.
COMMANDS = (
    "show",
    "groups",
    "calibrate",
    "plan",
    "bench",
    "cruise",
    "table2",
    "table3",
    "crowd",
    "demo",
    "ros2",
)

#: Subcommands registered by other subpackages: (module, function name).
EXTERNAL = (
    ("ompl_social.hardware.cli", "add_bridge_parser"),
    ("ompl_social.hardware.cli", "add_sim_vehicle_parser"),
)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="ompl-social",
        description="Group-aware social navigation: groups, proxemics fields, observation "
        "positions and VMD-RRT* planning on OMPL.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith(f"{__name__}.{name}"):
                continue
            raise
        mod.register(sub)
    for modname, fn in EXTERNAL:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name and modname.startswith(exc.name):
                continue
            raise
        if hasattr(mod, fn):
            getattr(mod, fn)(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        code = int(args.func(args) or 0)
    except OmplSocialError as exc:
        print(f"ompl-social {args.command}: error: {exc}", file=sys.stderr)
        code = 2
    except ValueError as exc:
        print(f"ompl-social {args.command}: error: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print(f"ompl-social {args.command}: interrupted", file=sys.stderr)
        code = 130
    except BrokenPipeError:
        code = 0
    finally:
        # OMPL objects still alive at exit make nanobind print "leaked instances";
        # collect reference cycles (Python subclasses of OMPL classes) while we still can.
        del args
        gc.collect()
    return code
