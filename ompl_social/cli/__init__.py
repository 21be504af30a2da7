"""The ``ompl-social`` command line.

Each subcommand lives in its own module of this package and exposes ``register(sub)``,
which adds an argparse sub-parser whose ``func(args) -> int`` runs it; ``bridge`` and
``sim-vehicle`` are registered by :mod:`ompl_social.hardware.cli` (:data:`EXTERNAL`).
:func:`main`, the one entry point (``ompl-social``, ``python -m ompl_social``), returns an
:class:`~ompl_social.errors.ExitStatus`: a :class:`~ompl_social.errors.TaskFailed` becomes
one line on stderr and 1, every other :class:`~ompl_social.errors.OmplSocialError` (and a
bad value found by the library, ``ValueError``) one line and 2, Ctrl-C 130. The options
every command shares are spelled once, in :mod:`ompl_social.cli.common`.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import logging
import sys
from collections.abc import Sequence

from ompl_social.errors import ExitStatus, OmplSocialError, TaskFailed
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
        getattr(mod, fn)(sub)  # its parser: ``func(args) -> int`` as every command's
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command line; its exit status (README.md, "Exit status")."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return ExitStatus.BAD_INPUT
    try:
        code = int(args.func(args) or 0)
    except TaskFailed as exc:
        print(f"ompl-social {args.command}: failed: {exc}", file=sys.stderr)
        code = ExitStatus.FAILED
    except (OmplSocialError, ValueError) as exc:
        print(f"ompl-social {args.command}: error: {exc}", file=sys.stderr)
        code = ExitStatus.BAD_INPUT
    except KeyboardInterrupt:
        print(f"ompl-social {args.command}: interrupted", file=sys.stderr)
        code = ExitStatus.INTERRUPTED
    except BrokenPipeError:
        code = ExitStatus.DONE
    finally:
        # OMPL objects still alive at exit make nanobind print "leaked instances";
        # collect reference cycles (Python subclasses of OMPL classes) while we still can.
        del args
        gc.collect()
    return code
