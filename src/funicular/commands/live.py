"""``funicular live``: form finding in the browser (a local viser server)."""

from __future__ import annotations

import argparse
import ipaddress
import secrets
import sys
import threading
import webbrowser
from pathlib import Path

from ..errors import ModelError
from ..live.access import check_token
from ..solvers.dynamics import INTEGRATORS
from ._common import load_target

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


def run(args: argparse.Namespace, *, ready: threading.Event | None = None) -> int:
    from ..live import LiveApp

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
    warning = exposure_warning(args.host)
    if warning:
        print(warning, file=sys.stderr)
        if token is None:  # reachable from elsewhere: only those given the address get in
            token = secrets.token_urlsafe(18)
    app = None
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
    except KeyboardInterrupt:
        print("\nfunicular live: stopping", flush=True)
    finally:
        clean = app.stop() if app is not None else True
    if not clean:
        print(
            f"funicular live: warning: the session did not stop within {app.stop_timeout:g} s; "
            "leaving it to end with the process",
            file=sys.stderr,
        )
    print("funicular live: stopped", flush=True)
    return 0
