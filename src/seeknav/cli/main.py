"""``seeknav``: robot navigation with recognition, from the command line.

Every subcommand has ``--help``. Errors are one line on stderr: exit code 2 for bad input
(a malformed file or option), 1 for a run that could not finish.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from typing import NoReturn, Sequence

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
    "convert": "seeknav.cli.convert",
    "info": "seeknav.cli.info",
    "features": "seeknav.cli.features",
    "match": "seeknav.cli.match",
    "recognize": "seeknav.cli.recognize",
    "recog-trial": "seeknav.cli.recog_trial",
    "node": "seeknav.cli.node",
    "launch": "seeknav.cli.launch",
    "naoqi-emulator": "seeknav.cli.naoqi_emulator",
}


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (exit code 2), like every
    other bad-input error of seeknav; ``--help`` still prints the full usage."""

    def error(self, message: str) -> "NoReturn":  # type: ignore[override]
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {text} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = OneLineParser(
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
    args, extra = parser.parse_known_args(argv)
    if extra:  # reported by the subcommand's parser, so the message names the subcommand
        subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        subparsers.choices.get(getattr(args, "command", None), parser).error(
            f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from seeknav.cli.runs import Terminated, signal_cause, terminate_on_sigterm
    from seeknav.io.outdir import release_all

    previous = terminate_on_sigterm()
    try:
        return int(args.run(args) or 0)
    except BadInput as exc:
        return _ended(args.command, f"error: {exc.one_line()}", 2)
    except SeeknavError as exc:
        return _ended(args.command, f"error: {exc}", 1)
    except Terminated:
        return _ended(args.command, "terminated", 128 + signal.SIGTERM, status="interrupted", signal_name="SIGTERM")
    except KeyboardInterrupt:
        return _ended(args.command, "interrupted", 130, status="interrupted", signal_name="SIGINT")
    except SystemError as exc:  # a signal inside compiled code (numba) arrives wrapped
        cause = signal_cause(exc)
        if isinstance(cause, Terminated):
            return _ended(args.command, "terminated", 128 + signal.SIGTERM, status="interrupted", signal_name="SIGTERM")
        if cause is not None:
            return _ended(args.command, "interrupted", 130, status="interrupted", signal_name="SIGINT")
        raise
    except BrokenPipeError:  # the reader went away (| head): stop quietly, as a Unix tool does
        _silence_stdout()
        return 128 + signal.SIGPIPE
    except OSError as exc:  # a full disk, a read-only or vanished folder: one line, nothing half-written
        where = f"{exc.filename}: " if exc.filename else ""
        return _ended(args.command, f"error: {where}{exc.strerror or exc}", 1)
    finally:
        release_all()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _ended(command: str, line: str, code: int, *, status: str = "failed", signal_name: str | None = None) -> int:
    """Print the one line of a run that did not finish and return its exit code. A ``--out``
    folder that this run wrote into without its report yet gets ``report.json`` saying how
    the run ended, so that an earlier run's report never stands beside this run's files."""
    print(f"seeknav {command}: {line}", file=sys.stderr)
    try:
        from seeknav.io.atomic import write_json_last_word
        from seeknav.io.outdir import written_without

        for folder in written_without("report.json"):
            ending = {"command": command, "status": status,
                      **({"interrupted": {"signal": signal_name}} if signal_name else {"error": line[len("error: "):]})}
            write_json_last_word(folder / "report.json", ending)
    except Exception:  # noqa: BLE001 - the report is a courtesy; the line and the exit code are the answer
        pass
    return code


def _silence_stdout() -> None:
    """Point standard output at /dev/null so that the interpreter's final flush cannot fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
