"""The ``funicular`` command.

Every sub-command is a module in :mod:`funicular.commands` that defines
``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``; this
module finds them, so adding a command touches no other file.

Exit codes:

- 0 success;
- 1 no equilibrium / not converged (results still written, marked), and an
  internal error: an exception funicular did not expect is a bug, so it is
  printed with its traceback and a request to report it;
- 2 bad input, including any ``ValueError`` or ``OSError`` a command raises
  (one line ``funicular: error: ...``; nothing written);
- 130 interrupted (Ctrl-C), 143 terminated (SIGTERM): both run the commands'
  clean-up, so no temporary or partial file is left.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import os
import pkgutil
import signal
import sys
import threading
import traceback
from collections.abc import Iterator, Sequence
from typing import NamedTuple

from . import __version__, commands
from .errors import FunicularError

__all__ = ["main", "build_parser", "command_modules", "Terminated"]

#: Exit codes of an interruption: 128 + the signal's number, as shells report them.
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: raised in the main thread so that clean-up runs as for Ctrl-C."""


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
    """The sub-command modules of :mod:`funicular.commands` (imported), in listing order."""
    modules = [importlib.import_module(c.module) for c in _commands()]
    return [m for m in modules if hasattr(m, "NAME") and hasattr(m, "run")]


def _command_named(argv: Sequence[str]) -> str:
    """The sub-command a command line asks for: its first word that is not an option."""
    return next((word for word in argv if not word.startswith("-")), "")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every sub-command.

    Option errors raise :class:`argparse.ArgumentError` (``exit_on_error``
    off) so that :func:`main` words them as every other bad input. With ``only``
    set to a command's name, only that command's module is imported and its
    options added; the others are listed by name and help alone (``only=""``
    lists them all so), which is all ``funicular --help`` and a run of one
    command need: start-up does not pay for the commands it does not run.
    """
    parser = argparse.ArgumentParser(
        prog="funicular",
        description="Structural form finding with particle-spring systems.",
        exit_on_error=False,
    )
    parser.add_argument("--version", action="version", version=f"funicular {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in _commands():
        p = sub.add_parser(
            command.name, help=command.help, description=command.help, exit_on_error=False
        )
        if only is None or only == command.name:
            module = importlib.import_module(command.module)
            module.add_arguments(p)
            p.set_defaults(_run=module.run)
    return parser


def _os_message(exc: OSError) -> str:
    if exc.strerror and exc.filename is not None:
        return f"{exc.strerror}: {exc.filename!r}"
    return str(exc) or type(exc).__name__


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[threading.Event]:
    """While inside, SIGTERM raises :class:`Terminated` in the main thread.

    The event it yields is set once SIGTERM came (a command that catches
    KeyboardInterrupt itself still exits 143). A second SIGTERM during the
    clean-up is ignored; the previous handler is restored on the way out.
    """
    received = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield received  # signal handlers belong to the main thread
        return

    def handler(signum: int, frame: object) -> None:
        if received.is_set():
            return
        received.set()
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield received
    finally:
        signal.signal(signal.SIGTERM, previous)


def _remove_temporaries() -> None:
    """Remove the temporary files of atomic writes an interruption cut short."""
    from .io.atomic import remove_temporaries

    remove_temporaries()


def _parse(argv: Sequence[str] | None) -> argparse.Namespace | int:
    """The parsed arguments, or the exit code when parsing ends the run (help, errors)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_command_named(argv))
    try:
        args = parser.parse_args(argv)
    except argparse.ArgumentError as exc:
        from .commands._common import option_message

        print(f"funicular: error: {option_message(exc)}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help, --version, argparse's own usage errors
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    return args


def _run(args: argparse.Namespace) -> int:
    """Run the command; turn what it raises into a message and an exit code."""
    try:
        return int(args._run(args) or 0)
    except BrokenPipeError:  # output piped into a pager or head that closed early
        sys.stderr.close()
        return 0
    except Terminated:
        _remove_temporaries()
        print("funicular: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        _remove_temporaries()
        print("funicular: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (FunicularError, ValueError) as exc:
        print(f"funicular: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"funicular: error: {_os_message(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print(
            "funicular: error: out of memory (the model is too big for this machine)",
            file=sys.stderr,
        )
        return 2
    except Exception:  # a bug: say where it came from, never hide it
        traceback.print_exc()
        print(
            "funicular: internal error: this is a bug in funicular; please report it "
            "with the command line and the traceback above",
            file=sys.stderr,
        )
        return 1


class _TerminalSafe:
    """A text stream writing through :func:`funicular.io.escape.terminal_text`.

    Names, units and groups come from files; printed as they are, an escape sequence
    in one would drive the user's terminal (clear it, retitle it, hide text). The
    commands' output goes through this, so every such character is shown as an escape.
    """

    def __init__(self, stream) -> None:
        from .io.escape import terminal_text

        self._stream = stream
        self._escape = terminal_text

    def write(self, text: str) -> int:
        self._stream.write(self._escape(text))
        return len(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


@contextlib.contextmanager
def _terminal_safe_output():
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _TerminalSafe(out), _TerminalSafe(err)
    try:
        yield
    finally:
        sys.stdout, sys.stderr = out, err


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (see the module notes)."""
    try:
        args = _parse(argv)  # imports the command's module: Ctrl-C may come meanwhile
    except KeyboardInterrupt:
        print("funicular: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if isinstance(args, int):
        return args
    with _sigterm_interrupts() as terminated, _terminal_safe_output():
        try:
            code = _run(args)
        except Terminated:  # arrived while a message was being printed
            code = EXIT_TERMINATED
        if terminated.is_set() and code != EXIT_TERMINATED:
            _remove_temporaries()
            print("funicular: terminated", file=sys.stderr)
            code = EXIT_TERMINATED
    return code


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
