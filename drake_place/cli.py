"""The `drake-place` command line: thin subcommands over library functions.

Each subcommand is a module of `drake_place.commands` (listed in COMMANDS). Errors a user can
cause (`UserError`) print one line naming the thing and what was expected, and exit 2; internal
errors still show a traceback. `--verbose` (before or after the subcommand) shows the INFO logs
of our own packages (`drake_place`, `station`, `optimization`), not those of the libraries
underneath.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import select
import sys
import time

from drake_place.errors import UserError
from drake_place.io.json_output import CheckoutCommit

# One line per subcommand module, in the order `--help` lists them.
COMMANDS = [
    "drake_place.commands.scenarios",
    "drake_place.commands.scenes",
    "drake_place.commands.assets",
    "drake_place.commands.show",
    "drake_place.commands.dataset",
    "drake_place.commands.demo",
    "drake_place.commands.perceive",
    "drake_place.commands.train",
    "drake_place.commands.evaluate",
    "drake_place.commands.place",
    "drake_place.commands.solve",
    "drake_place.commands.run",
    "drake_place.commands.experiment",
]
# The loggers `--verbose` turns to INFO.
OUR_LOGGERS = ("drake_place", "station", "optimization")
LOG_FORMAT = "%(levelname)s %(name)s: %(message)s"

_LOG = logging.getLogger(__name__)


def _parser() -> argparse.ArgumentParser:
    modules = [importlib.import_module(name) for name in COMMANDS]
    parser = argparse.ArgumentParser(
        prog="drake-place",
        description="Learning to place new objects in a scene, on Drake.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n" + "\n".join(f"  {m.EXAMPLE}" for m in modules),
    )
    parser.add_argument("--verbose", action="store_true", help="log what happens")
    # The same flag after the subcommand; SUPPRESS keeps it from resetting the one before.
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument(
        "--verbose", action="store_true", default=argparse.SUPPRESS, help="log what happens"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in modules:
        p = sub.add_parser(
            module.NAME,
            help=module.HELP,
            description=module.HELP,
            epilog=f"example:\n  {module.EXAMPLE}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
            parents=[verbose],
        )
        module.add_arguments(p)
        p.set_defaults(func=module.run)
    return parser


def ConfigureLogging(verbose: bool) -> None:
    """Warnings from everything; with `verbose`, also INFO from OUR_LOGGERS."""
    logging.basicConfig(level=logging.WARNING, format=LOG_FORMAT)
    for name in OUR_LOGGERS:
        logging.getLogger(name).setLevel(logging.INFO if verbose else logging.NOTSET)


def _close_progress_bars() -> None:
    """Ends any tqdm bar an error interrupted, so the error starts its own line."""
    tqdm = sys.modules.get("tqdm")
    if tqdm is not None:
        for bar in list(getattr(tqdm.tqdm, "_instances", ())):
            bar.close()


def _stdout_reader_gone() -> bool:
    """Whether stdout is a pipe whose reader has closed it (`drake-place scenarios --json |
    head`)."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):
        return False


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    ConfigureLogging(args.verbose)
    CheckoutCommit()  # The commit of the code that runs, before it runs (RunRecord).
    start = time.perf_counter()
    try:
        code = args.func(args)
    except UserError as e:
        _close_progress_bars()
        message = " ".join(str(e).split())  # One line, whatever the message held.
        print(f"drake-place: error: {message}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        if not _stdout_reader_gone():
            raise
        # The reader wanted no more; exit quietly, as `cat` does (128 + SIGPIPE).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    _LOG.info("%s: done in %.1f s", args.command, time.perf_counter() - start)
    return code


if __name__ == "__main__":
    sys.exit(main())
