"""The `drake-place` command line: thin subcommands over library functions.

Each subcommand is a module of `drake_place.commands` (listed in COMMANDS). Errors a user can
cause (`UserError`) print one line naming the thing and what was expected, and exit 2; internal
errors still show a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from drake_place.errors import UserError

# One line per subcommand module, in the order `--help` lists them.
COMMANDS = [
    "drake_place.commands.scenarios",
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
]


def _parser() -> argparse.ArgumentParser:
    modules = [importlib.import_module(name) for name in COMMANDS]
    parser = argparse.ArgumentParser(
        prog="drake-place",
        description="Learning to place new objects in a scene, on Drake.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n" + "\n".join(f"  {m.EXAMPLE}" for m in modules),
    )
    parser.add_argument("--verbose", action="store_true", help="log what happens")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in modules:
        p = sub.add_parser(
            module.NAME,
            help=module.HELP,
            description=module.HELP,
            epilog=f"example:\n  {module.EXAMPLE}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(func=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s"
    )
    try:
        return args.func(args)
    except UserError as e:
        print(f"drake-place: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
