"""The ``toolmacgyver`` command line: one sub-command per module in :mod:`toolmacgyver.commands`.

Each command module defines ``register(subparsers)``, which adds its parser and sets ``run`` as the parser's
default ``func``. Heavy imports (robosuite, rerun) happen inside ``run``, so ``--help`` stays fast.
A :class:`~toolmacgyver.errors.ToolMacgyverError` is a user mistake or an environment problem: it is printed
as one line, without a traceback, and the exit status is 2. ``kill`` (SIGTERM) and a closed terminal (SIGHUP)
stop a command as Ctrl-C does, so what it has finished is saved (attempt logs, summaries, recordings); the
exit status is 128 + the signal's number (130 for Ctrl-C).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys
import threading
from collections.abc import Sequence

from . import __version__
from ._quiet import quiet_robosuite
from .errors import EnvironmentProblem, ToolMacgyverError


def command_modules() -> list[str]:
    """Names of the command modules in :mod:`toolmacgyver.commands`, alphabetically."""
    from . import commands

    return sorted(
        info.name for info in pkgutil.iter_modules(commands.__path__) if not info.name.startswith("_")
    )


class _Parser(argparse.ArgumentParser):
    """argparse, with a mistake on the command line said in one line (not after the usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="toolmacgyver",
        description="Construct a tool from parts on a table: superquadric fitting, construction ranking "
        "(Nair et al., ICRA 2019) and robosuite build-and-test.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--verbose", action="store_true", help="also show robosuite's startup messages (hidden by default)"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in command_modules():
        importlib.import_module(f"{__package__}.commands.{name}").register(subparsers)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is, so it unwinds as it does on Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, frame):
    raise Terminated(signum)


#: Signals that stop a command as Ctrl-C does.
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


def _check_environment(args: argparse.Namespace) -> None:
    """Refuse an unknown ``MUJOCO_GL`` before a command imports MuJoCo, which raises on it with a traceback
    (``doctor``, whose parser sets ``reports_environment``, reports it as one of its checks instead)."""
    from ._gl import unknown_backend

    unknown = unknown_backend()
    if unknown is not None and not getattr(args, "reports_environment", False):
        problem, fix = unknown
        raise EnvironmentProblem(f"{problem}; fix: {fix}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.verbose:
        quiet_robosuite()
    previous = {}
    if threading.current_thread() is threading.main_thread():  # signal handlers live in the main thread
        previous = {sig: signal.signal(sig, _terminate) for sig in STOP_SIGNALS}
    try:
        _check_environment(args)
        status = args.func(args)
    except ToolMacgyverError as error:
        print(f"toolmacgyver {args.command}: error: {error}", file=sys.stderr)
        return 2
    except Terminated as stop:
        name = signal.Signals(stop.signum).name
        print(f"toolmacgyver {args.command}: stopped by {name}; what had finished is saved", file=sys.stderr)
        return 128 + stop.signum
    except KeyboardInterrupt:
        print(f"toolmacgyver {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return int(status or 0)


if __name__ == "__main__":
    sys.exit(main())
