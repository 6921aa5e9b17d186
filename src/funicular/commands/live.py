"""``funicular live``: form finding in the browser (a local viser server).

Ctrl-C stops it with exit code 0 (it is how a user ends the viewer); SIGTERM
with 143, as it ends every command. Either way the process is gone within
:data:`STOP_SECONDS` of the signal: the scene publisher, the session and the
server get part of that in all, and a watchdog ends the process when the rest
runs out, whatever still runs (the viewer writes a file only on *Save*,
through a temporary file and a rename, and the watchdog removes an unfinished
one, so the file is left as it was).
"""

from __future__ import annotations

import argparse
import faulthandler
import ipaddress
import os
import secrets
import sys
import threading
import time
import webbrowser
from pathlib import Path

from ..errors import ModelError
from ..live.access import check_token
from ..solvers.dynamics import INTEGRATORS
from ._common import load_target

#: Seconds from Ctrl-C or SIGTERM to the end of the process, whatever still runs then.
STOP_SECONDS = 5.0
#: Of those, the seconds the viewer's own stop may take (the rest is the interpreter's exit).
_APP_STOP_SECONDS = 3.0

NAME = "live"
HELP = "open a model or example in the browser and watch it fall into shape while you edit it"
ORDER = 30


def exposure_warning(host: str) -> str | None:
    """The warning printed when ``host`` is reachable from other machines, else None.

    >>> exposure_warning("127.0.0.1") is None, exposure_warning("localhost") is None
    (True, True)
    >>> "anyone who can reach this machine" in exposure_warning("0.0.0.0")
    True
    """
    if host == "localhost":
        return None
    try:
        if ipaddress.ip_address(host).is_loopback:
            return None
    except ValueError:
        pass
    return (
        f"funicular: warning: listening on {host}: anyone who can reach this machine "
        "and has the printed address (it carries the token) can open and edit the session, "
        "over plain HTTP"
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model or result file (JSON) or the name of a built-in example")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument(
        "--port",
        type=int,
        default=8080,
        help="port (default 8080; the next free one if taken; 0: any)",
    )
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument(
        "--integrator",
        choices=INTEGRATORS,
        default="implicit",
        help="time integrator (default implicit)",
    )
    p.add_argument("--dt", type=float, default=1 / 30, help="time step in s (default 1/30)")
    p.add_argument("--paused", action="store_true", help="open paused (press Play in the page)")
    p.add_argument(
        "--token",
        help="a secret every client must present (letters, digits, - _ . ~); the printed "
        "address carries it, programs connect to ws://HOST:PORT/?token=SECRET. Default: "
        "none on a loopback --host, a random one otherwise",
    )


def _exit_by(seconds: float, code: int) -> None:
    """End the process with ``code`` ``seconds`` from now if it is still running then.

    A daemon thread covers the Python side of the exit (threads joined, exit
    handlers); for the interpreter's own clean-up after that, which no thread
    can interrupt, faulthandler's timer ends the process (exit code 1) a
    second later.
    """
    from ..io.atomic import remove_temporaries  # imported now: a late import could block

    def watchdog() -> None:
        time.sleep(seconds)
        remove_temporaries()  # an unfinished Save: its target file is left as it was
        try:
            print(
                f"funicular live: warning: still stopping after {seconds:g} s; exiting now",
                file=sys.__stderr__,
                flush=True,
            )
            sys.__stdout__.flush()
        finally:
            os._exit(code)

    threading.Thread(target=watchdog, name="funicular-live-deadline", daemon=True).start()
    if not _QUIET:  # faulthandler writes its report here; it must stay open until the end
        _QUIET.append(open(os.devnull, "w"))  # noqa: SIM115
    faulthandler.dump_traceback_later(seconds + 1.0, exit=True, file=_QUIET[0])


_QUIET: list = []


def run(args: argparse.Namespace, *, ready: threading.Event | None = None) -> int:
    from ..cli import EXIT_TERMINATED, Terminated
    from ..live import LiveApp
    from ..live.app import check_listen

    if not 0 <= args.port <= 65535:
        raise ModelError(f"--port must be between 0 and 65535, got {args.port}")
    if not args.dt > 0:
        raise ModelError(f"--dt must be > 0, got {args.dt}")
    token = getattr(args, "token", None)
    try:
        check_token(token)
    except ModelError as exc:
        raise ModelError(f"--token: {exc}") from None
    model, positions = load_target(args.model)
    source = Path(args.model) if Path(args.model).is_file() and positions is None else None
    check_listen(args.host, args.port)
    warning = exposure_warning(args.host)
    if warning:
        print(warning, file=sys.stderr)
        if token is None:  # reachable from elsewhere: only those given the address get in
            token = secrets.token_urlsafe(18)
    app = None
    code = 0
    try:
        try:
            app = LiveApp(
                model,
                positions=positions,
                host=args.host,
                port=args.port,
                source=source,
                integrator=args.integrator,
                dt=args.dt,
                start=not args.paused,
                token=token,
                stop_timeout=_APP_STOP_SECONDS,
            )
            name = "".join(c for c in (model.name or args.model) if c.isprintable())
            print(f"funicular live: {name} at {app.url}  (Ctrl-C stops)", flush=True)
            if not args.no_browser:
                webbrowser.open(app.url)
            if ready is not None:
                ready.set()
            idle = threading.Event()
            while not idle.wait(0.5):  # a short wait: signals are handled between waits
                pass
        except KeyboardInterrupt as exc:
            code = EXIT_TERMINATED if isinstance(exc, Terminated) else 0
            _exit_by(STOP_SECONDS, code)
            print("\nfunicular live: stopping", flush=True)
    finally:
        if app is not None:
            _stop(app)
    if code == EXIT_TERMINATED:
        raise Terminated()  # the command line's own clean-up, message and exit code
    return code


def _stop(app) -> None:
    """Stop ``app`` and say so; a second Ctrl-C cuts it short."""
    try:
        clean = app.stop()
    except KeyboardInterrupt:  # the watchdog still ends the process in time
        clean = False
    if not clean:
        print(
            f"funicular live: warning: the viewer did not stop within {app.stop_timeout:g} s; "
            "leaving the rest to end with the process",
            file=sys.stderr,
        )
    print("funicular live: stopped", flush=True)
