"""The ``polyopt`` command line.

The shell sits outside the layers of ``../shared/DESIGN.md``: it may import any
layer, and nothing imports it.  Each subcommand lives in its own module that
defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``;
add a module to ``_SUBCOMMANDS`` to register it.  Bad input exits with code 2
and one line on stderr naming the setting.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "build_parser"]

# module names under polyopt.cli, in the order shown by --help
_SUBCOMMANDS = ("_constants", "_run", "_derive", "_campaign", "_repro", "_compare")


def _load(name: str):
    return importlib.import_module(f"polyopt.cli.{name}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="polyopt",
        description="Sampled-data control and polynomial optimisation for L2 halo orbits.",
    )
    from polyopt import __version__

    parser.add_argument("--version", action="version", version=f"polyopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in _SUBCOMMANDS:
        mod = _load(modname)
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``polyopt`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from polyopt.errors import PolyoptError

    try:
        return int(args._run(args) or 0)
    except (PolyoptError, ValueError, TypeError, KeyError, FileNotFoundError) as exc:
        # one clear line, exit code 2 (argparse's code for bad usage)
        msg = str(exc) if not isinstance(exc, KeyError) else str(exc.args[0])
        print(f"polyopt {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
