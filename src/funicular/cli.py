"""The ``funicular`` command.

Every sub-command is a module in :mod:`funicular.commands` that defines
``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``; this
module finds them, so adding a command touches no other file.

Exit codes: 0 success, 1 no equilibrium / not converged (results still written,
marked), 2 bad input (nothing written).
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence
from typing import NamedTuple

from . import __version__, commands
from .errors import FunicularError

__all__ = ["main", "build_parser", "command_modules"]


class _Command(NamedTuple):
    """What the parser needs to list a sub-command, read without importing it."""

    name: str
    help: str
    order: int
    module: str


def _constants(path: str) -> dict[str, object]:
    """The module-level one-line ``NAME = ...``, ``HELP = ...`` and ``ORDER = ...`` literals.

    A line scan, not a parse of the whole file: listing the commands should cost
    nothing next to the interpreter's start.
    """
    found: dict[str, object] = {}
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                name, sep, value = line.partition(" = ")
                if sep and name in ("NAME", "HELP", "ORDER"):
                    with contextlib.suppress(ValueError, SyntaxError):
                        found[name] = ast.literal_eval(value.strip())
                    if len(found) == 3:
                        break
    except (OSError, UnicodeDecodeError):
        return {}
    return found


def _commands() -> list[_Command]:
    """Every sub-command module of :mod:`funicular.commands`, in listing order.

    A module's ``NAME``, ``HELP`` and ``ORDER`` are read from its source, so that
    listing the commands imports none of them (and nothing they need); a module
    whose constants are not plain literals is imported to read them.
    """
    found = []
    for info in pkgutil.iter_modules(commands.__path__):
        if info.name.startswith("_"):
            continue
        module = f"{commands.__name__}.{info.name}"
        path = os.path.join(getattr(info.module_finder, "path", ""), f"{info.name}.py")
        values = _constants(path)
        if not (isinstance(values.get("NAME"), str) and isinstance(values.get("HELP"), str)):
            imported = importlib.import_module(module)
            if not (hasattr(imported, "NAME") and hasattr(imported, "run")):
                continue
            values = {"NAME": imported.NAME, "HELP": imported.HELP, **values}
            values.setdefault("ORDER", getattr(imported, "ORDER", 50))
        order = values.get("ORDER", 50)
        order = order if isinstance(order, int) else 50
        found.append(_Command(values["NAME"], values["HELP"], order, module))
    return sorted(found, key=lambda c: c.order)


def command_modules() -> list:
    """The sub-command modules themselves (imported), in listing order."""
    modules = [importlib.import_module(c.module) for c in _commands()]
    return [m for m in modules if hasattr(m, "NAME") and hasattr(m, "run")]


def _command_named(argv: Sequence[str]) -> str:
    """The sub-command a command line asks for: its first word that is not an option."""
    return next((word for word in argv if not word.startswith("-")), "")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every sub-command.

    With ``only`` set to a command's name, only that command's module is imported
    and its options added; the others are listed by name and help alone (``only=""``
    lists them all so), which is all ``funicular --help`` and a run of one command
    need: start-up does not pay for the modules of commands it does not run.
    """
    parser = argparse.ArgumentParser(
        prog="funicular",
        description="Structural form finding with particle-spring systems.",
    )
    parser.add_argument("--version", action="version", version=f"funicular {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in _commands():
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        if only is None or only == command.name:
            module = importlib.import_module(command.module)
            module.add_arguments(p)
            p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_command_named(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except FunicularError as exc:
        print(f"funicular: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a pager or head that closed early
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("funicular: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
