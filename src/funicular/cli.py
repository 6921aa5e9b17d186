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
import contextlib
import importlib
import pkgutil
import signal
import sys
import threading
import traceback
from collections.abc import Iterator, Sequence

from . import __version__, commands
from .commands._common import option_message
from .errors import FunicularError

__all__ = ["main", "build_parser", "command_modules", "Terminated"]

#: Exit codes of an interruption: 128 + the signal's number, as shells report them.
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: raised in the main thread so that clean-up runs as for Ctrl-C."""


def command_modules() -> list:
    """The sub-command modules of :mod:`funicular.commands`, in their listing order."""
    found = []
    for info in pkgutil.iter_modules(commands.__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "NAME") and hasattr(module, "run"):
            found.append(module)
    return sorted(found, key=lambda m: getattr(m, "ORDER", 50))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command.

    Option errors raise :class:`argparse.ArgumentError` (``exit_on_error``
    off) so that :func:`main` words them as every other bad input.
    """
    parser = argparse.ArgumentParser(
        prog="funicular",
        description="Structural form finding with particle-spring systems.",
        exit_on_error=False,
    )
    parser.add_argument("--version", action="version", version=f"funicular {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in command_modules():
        p = sub.add_parser(
            module.NAME, help=module.HELP, description=module.HELP, exit_on_error=False
        )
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
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except argparse.ArgumentError as exc:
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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (see the module notes)."""
    args = _parse(argv)
    if isinstance(args, int):
        return args
    with _sigterm_interrupts() as terminated:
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
