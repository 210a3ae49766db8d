"""``seeknav``: robot navigation with recognition, from the command line.

Every subcommand has ``--help``. Errors are one line on stderr: exit code 2 for bad input
(a malformed file or option), 1 for a run that could not finish.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from seeknav import __version__

# subcommand name -> module under seeknav.cli; each module has add_parser(subparsers) and run(args)
COMMANDS = {
    "sim": "seeknav.cli.sim",
    "nav-trial": "seeknav.cli.nav_trial",
    "demo": "seeknav.cli.demo",
    "find-object": "seeknav.cli.find_object",
    "scenarios": "seeknav.cli.scenarios",
    "odom": "seeknav.cli.odom",
    "lines": "seeknav.cli.lines",
    "eval-slam": "seeknav.cli.eval_slam",
    "slam": "seeknav.cli.slam",
    "laser": "seeknav.cli.laser",
    "features": "seeknav.cli.features",
    "match": "seeknav.cli.match",
    "recognize": "seeknav.cli.recognize",
}


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = argparse.ArgumentParser(
        prog="seeknav",
        description="Robot navigation with recognition: a 2D laser, a camera, maps, plans and missions.",
        epilog="Run 'seeknav COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"seeknav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        importlib.import_module(module).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from seeknav.errors import BadInput, SeeknavError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args.run(args) or 0)
    except BadInput as exc:
        print(f"seeknav {args.command}: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except SeeknavError as exc:
        print(f"seeknav {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"seeknav {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
