"""The live viewer: a viser server showing a :class:`~funicular.session.Session`.

One :class:`LiveApp` owns one viser server and one session, and this module
is its life cycle: start the server and admit only the viewer's own page
(:mod:`funicular.live.access`), open a model into a new session, route edits
and messages, stop everything. The parts it is made of live beside it:

- :mod:`funicular.live.publish`: the thread that draws the newest frame,
  throttled to ``rate`` updates per second and to a byte budget;
- :mod:`funicular.live.selection`: what is selected, click picking, the gizmo;
- :mod:`funicular.live.files`: open, download, save and export;
- :mod:`funicular.live.panels`: one module per GUI folder.

GUI callbacks turn into session edits; an edit the session rejects
(:class:`~funicular.errors.ModelError`) is shown in the page and changes
nothing. The GUI and the scene are shared: every tab on the server sees the
same model, selection and controls; a tab that closes leaves the session
running.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FunicularError, ModelError
from ..model import Model
from ..options import DynamicsOptions
from ..session.settling import settling_drag
from ..solvers.dynamics import INTEGRATORS
from . import access, panels, scene
from .files import ModelFiles
from .publish import ScenePublisher
from .selection import Selection

__all__ = ["LiveApp", "INTEGRATORS", "check_listen", "RESOLVE_SECONDS", "START_SECONDS"]

#: Seconds the host name may take to resolve before :func:`check_listen` gives up.
RESOLVE_SECONDS = 10.0
#: Seconds the server may take to start listening before :class:`LiveApp` gives up.
START_SECONDS = 60.0


def _viser():
    try:
        import viser
    except ImportError:  # pragma: no cover - depends on the environment
        raise FunicularError("the live viewer needs viser: pip install 'funicular[live]'") from None
    return viser


def _where(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def _resolve(host: str, port: int, timeout: float) -> list[tuple]:
    """The addresses a server on ``host``:``port`` binds (as asyncio resolves them).

    The lookup runs in a thread of its own so that a name server that does not
    answer costs ``timeout`` seconds, not the resolver's own retries.
    """
    found: dict[str, Any] = {}
    done = threading.Event()

    def lookup() -> None:
        try:
            found["addresses"] = socket.getaddrinfo(
                host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
            )
        except (OSError, UnicodeError, ValueError) as exc:  # IDNA refuses a long label
            found["error"] = exc
        finally:
            done.set()

    threading.Thread(target=lookup, name="funicular-live-resolve", daemon=True).start()
    if not done.wait(timeout):
        raise ModelError(
            f"cannot listen on {_where(host, port)}: the name did not resolve within {timeout:g} s"
        )
    if "error" in found:
        exc = found["error"]
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ModelError(f"cannot listen on {_where(host, port)}: {reason}")
    return found["addresses"]


def check_listen(host: str, port: int, *, timeout: float = RESOLVE_SECONDS) -> None:
    """Raise :class:`~funicular.errors.ModelError` unless a server can listen on ``host``.

    ``host`` must resolve (within ``timeout`` seconds) and each of its addresses
    must take a socket bound to ``port``; a port in use is no obstacle (the
    server moves on to the next free one).

    >>> check_listen("127.0.0.1", 0)
    >>> check_listen("999.1.1.1", 8080)
    Traceback (most recent call last):
    ...
    funicular.errors.ModelError: cannot listen on 999.1.1.1:8080: Name or service not known
    """
    for family, kind, proto, _, address in _resolve(host, port, timeout):
        with socket.socket(family, kind, proto) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as asyncio does
            if family == socket.AF_INET6:
                probe.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            try:
                probe.bind(address)
            except OSError as exc:
                if exc.errno != errno.EADDRINUSE:
                    reason = exc.strerror or str(exc)
                    raise ModelError(f"cannot listen on {_where(host, port)}: {reason}") from None


def _start_server(viser: Any, host: str, port: int) -> Any:
    """A started viser server on ``host``:``port``, or an error within :data:`START_SECONDS`.

    viser binds in a thread of its own and, when no port binds, ends that thread
    while its constructor waits for it for ever: the constructor runs in a helper
    thread here, watched until it returns, the server thread ends, or time is up.
    """
    server = viser.ViserServer.__new__(viser.ViserServer)
    outcome: dict[str, BaseException] = {}
    done = threading.Event()

    def construct() -> None:
        try:
            server.__init__(host=host, port=port, verbose=False)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            outcome["error"] = exc
        finally:
            done.set()

    threading.Thread(target=construct, name="funicular-live-start", daemon=True).start()
    deadline = time.monotonic() + START_SECONDS
    while not done.wait(0.05):
        websock = vars(server).get("_websock_server")  # set before viser starts its thread
        thread = getattr(websock, "_server_thread", None)
        if thread is not None and thread.ident is not None and not thread.is_alive():
            if done.is_set():
                break
            raise ModelError(
                f"cannot listen on {_where(host, port)}: the server's thread ended without "
                "binding a port"
            )
        if time.monotonic() > deadline:
            raise FunicularError(
                f"cannot listen on {_where(host, port)}: the server did not start within "
                f"{START_SECONDS:g} s"
            )
    if "error" in outcome:
        raise outcome["error"]
    return server


class LiveApp:
    """A browser view of a live session.

    Parameters
    ----------
    model : Model
        What to show; a copy goes into the session.
    positions : (n, 3) array, optional
        Start from these positions (a result file's form) instead of the drawn ones.
    host, port : str, int
        Where to listen. ``port=0`` picks a free port; see :attr:`port`.
    source : str or Path, optional
        The model file the model came from; "Save to file" writes there.
    rate : float
        Most scene updates per second.
    byte_rate : float
        Most scene bytes per second (all clients together); large models are
        sent less often rather than falling behind.
    max_springs, max_points : int
        Springs / particles drawn at most (evenly decimated above).
    integrator, dt, kinetic_damping
        Passed to the :class:`~funicular.session.Session` (defaults: those of
        :class:`~funicular.options.DynamicsOptions`).
    drag : float, optional
        Viscous drag on every particle. Default None: each model opened or created
        gets the drag that damps its lowest mode critically
        (:func:`~funicular.session.settling.settling_drag`); a drag given here or
        typed in the page is kept for the models opened after it.
    realtime : bool
        Pace simulated time with the clock. Default False: the session steps as
        fast as it can and rests once the form has settled (``Session.start``'s
        ``rest``), stepping again at the next edit.
    start : bool
        Start the session's stepping thread at once (paused otherwise).
    token : str, optional
        A secret every client must present (``ws://HOST:PORT/?token=...``; the
        page at :attr:`url` does). Without one, browsers are admitted by their
        page's origin alone and clients without an ``Origin`` not at all (see
        :mod:`funicular.live.access`).
    stop_timeout : float
        Seconds :meth:`stop` waits in all for the publisher, the session's
        thread and the server.

    Raises
    ------
    ModelError
        The server cannot listen on ``host`` (see :func:`check_listen`).

    Attributes
    ----------
    session : Session
        The session of the model shown (a new one per opened model).
    panels : Panels
        The GUI folders (``panels.run.play_button``, ``panels.loads.gravity_slider``, …).
    publisher, selection, files
        The scene publisher, the selection and the file actions.
    messages : list of str
        The last 50 notes and refusals shown in the page.
    refused : list of str
        Why the last (up to 50) refused websocket connections were refused.
    """

    def __init__(
        self,
        model: Model,
        *,
        positions: np.ndarray | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        source: str | Path | None = None,
        rate: float = 60.0,
        byte_rate: float = 60e6,
        max_springs: int = 60_000,
        max_points: int = 60_000,
        integrator: str = DynamicsOptions.integrator,
        dt: float = DynamicsOptions.dt,
        drag: float | None = None,
        kinetic_damping: bool = DynamicsOptions.kinetic_damping,
        realtime: bool = False,
        start: bool = True,
        token: str | None = None,
        stop_timeout: float = 10.0,
    ) -> None:
        viser = _viser()
        access.check_token(token)
        if not rate > 0 or not byte_rate > 0:
            raise ModelError(f"rate and byte_rate must be > 0, got {rate} and {byte_rate}")
        self.token = token
        self.stop_timeout = float(stop_timeout)
        self.refused: list[str] = []
        self._host = host
        # the session shares the cores with this server and the browser: a parallel sparse
        # solve would wait on a descheduled thread, so the step runs on one (see
        # Integrator's factor_threads)
        self.dynamics = DynamicsOptions(
            integrator=integrator,
            dt=dt,
            drag=DynamicsOptions.drag if drag is None else drag,
            kinetic_damping=kinetic_damping,
            factor_threads=1,
        )
        #: Each model opened or created gets its settling drag (until a drag is set).
        self.auto_drag = drag is None
        self.realtime = bool(realtime)
        self.autostart = bool(start)
        self.lock = threading.RLock()
        self._quiet = threading.local()  # set while this thread writes widget values
        self._refresh_wanted = threading.Event()
        self._shown_key: tuple | None = None
        self.standing = False
        #: The height the standing view mirrors about (None: the highest support's level).
        self.standing_datum: float | None = None
        self.session = None
        self.initial_model: Model | None = None
        self.messages: list[str] = []
        self._subscription = None
        self._stopped = False
        self._server_stopper: threading.Thread | None = None

        check_listen(host, port)
        self.server = _start_server(viser, host, port)
        try:
            self._guard_connections()
            self.server.scene.set_up_direction("+z")
            gui = self.server.gui
            gui.configure_theme(control_width="large", dark_mode=False)
            self.message_md = gui.add_markdown("Drag a support, click a particle or a spring.")
            self.files = ModelFiles(self)
            self.panels = panels.build(self)
            self.publisher = ScenePublisher(
                self,
                rate=rate,
                byte_rate=byte_rate,
                max_springs=max_springs,
                max_points=max_points,
            )
            self.selection = Selection(self)
            self.server.on_client_connect(self.frame_client)
            self.server.on_client_connect(lambda client: self.refresh())
            self.open_model(model, positions=positions, label=None, source=source)
        except BaseException:  # a model that does not open leaves no server listening
            if self.session is not None:
                with contextlib.suppress(FunicularError):
                    self.session.stop(timeout=self.stop_timeout)
            self.server.stop()
            raise
        self.publisher.start()
        self._refresher = threading.Thread(
            target=self._refresh_loop, name="funicular-live-refresh", daemon=True
        )
        self._refresher.start()

    # ------------------------------------------------------------------ the server
    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        """The page's address; with a token, one that makes the page present it."""
        host = self.server.get_host()
        host = "127.0.0.1" if host in access.WILDCARD_HOSTS else host
        host = f"[{host}]" if ":" in host else host
        page = f"http://{host}:{self.port}/"
        if self.token is None:
            return page
        # viser's page connects to the websocket its ?websocket= parameter names
        return f"{page}?websocket=ws://{host}:{self.port}/?token={self.token}"

    def _guard_connections(self) -> None:
        """Refuse every websocket that :func:`~funicular.live.access.refusal` refuses.

        The check runs when viser has accepted the handshake and before it sends
        the client anything or reads from it: a refused client gets a close frame
        (1008, policy violation) with the reason, and nothing else.
        """
        ws = self.server._websock_server
        connections = getattr(ws, "_live_connections", None)
        if not isinstance(connections, dict):  # pragma: no cover - another viser
            raise FunicularError(
                "this viser version offers no hook to check a client's origin; "
                "install the version funicular's 'live' extra names"
            )

        async def vet(conn: Any) -> None:
            connection = connections.get(conn.client_id)
            if connection is not None:
                await self._vet(connection)

        ws.on_client_connect(vet)
        loop = ws._background_event_loop
        for connection in tuple(connections.values()):  # any that came before the hook
            asyncio.run_coroutine_threadsafe(self._vet(connection), loop)

    async def _vet(self, connection: Any) -> None:
        request = connection.request
        reason = access.refusal(
            request.headers.get("Origin"),
            request.headers.get("Host"),
            request.path,
            bound_host=self._host,
            port=self.port,
            token=self.token,
        )
        if reason is None:
            return
        from websockets.exceptions import ConnectionClosedError
        from websockets.frames import Close

        self.refused.append(reason)
        del self.refused[:-50]
        sent = Close(1008, reason.encode()[:120].decode(errors="ignore"))

        async def nothing(*args: Any, **kwargs: Any) -> Any:
            raise ConnectionClosedError(None, sent)

        # viser reads this connection once the connect callbacks return; what the client
        # sent before the close (frames pipelined with the handshake, or sent while the
        # close is in flight) is still queued in it and must never be read
        connection.recv = nothing
        await connection.close(sent.code, sent.reason)

    def frame_client(self, client: Any) -> None:
        """Point ``client``'s camera at the whole net (every new tab, *Frame model*)."""
        self.panels.view.frame(client)

    # ------------------------------------------------------------------ life cycle
    def stop(self) -> bool:
        """Stop the publisher, the session and the server within ``stop_timeout`` s (idempotent).

        The three share one deadline. Returns True when all of them ended by it;
        what is still running then is left to end with the process (the threads
        are daemons, and nothing of theirs writes a file).
        """
        if not self._stopped:
            self._stopped = True
            deadline = time.monotonic() + self.stop_timeout

            def left() -> float:
                return max(deadline - time.monotonic(), 0.0)

            self._refresh_wanted.set()
            self.publisher.stop(timeout=left())
            self.selection.stop()
            self._refresher.join(left())
            if self._subscription is not None:
                self._subscription.remove()
                self._subscription = None
            if self.session is not None:
                with contextlib.suppress(FunicularError):  # still stepping: reported below
                    self.session.stop(timeout=left())
            stopper = threading.Thread(
                target=self.server.stop, name="funicular-live-stop", daemon=True
            )
            stopper.start()
            stopper.join(left())
            self._server_stopper = stopper
        s = self.session
        session_ended = s is None or not (s.running or s.paused)
        return (
            session_ended
            and not self.publisher.thread.is_alive()
            and not self._server_stopper.is_alive()
        )

    def __enter__(self) -> LiveApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _close_session(self) -> None:
        if self._subscription is not None:
            self._subscription.remove()
            self._subscription = None
        if self.session is not None:
            self.session.stop(timeout=self.stop_timeout)

    def open_model(
        self,
        model: Model,
        *,
        positions: np.ndarray | None = None,
        label: str | None = None,
        source: str | Path | None = None,
    ) -> None:
        """Replace the shown model (and its session) with ``model``.

        ``source`` is the model file it came from, the only file *Save to file*
        may then write; None (an example, an upload) leaves nothing to save to.
        """
        from ..session import Session

        model = model.copy()
        if positions is not None:
            positions = np.asarray(positions, dtype=float)
            if positions.shape != model.positions.shape:
                raise ModelError(
                    f"start positions have shape {positions.shape}, the model needs "
                    f"{model.positions.shape}"
                )
            model = model.replace(validate=False, positions=positions)
        model.validate()
        options = self.dynamics
        if self.auto_drag:
            options = options.replace(drag=settling_drag(model))
        session = Session(model, options=options)
        with self.lock:
            self._close_session()
            self.session = session
            self.initial_model = model
            self.panels.loads.restart(model)
            self.selection.clear()
            self.publisher.reset(model)
            self.files.set_source(source, label)
            self.panels.sync()
            eye, target = scene.camera_framing(model.positions)
            self.server.initial_camera.position = tuple(eye)
            self.server.initial_camera.look_at = tuple(target)
            if label is not None:
                self.note(f"opened {label}")
            self._subscription = session.subscribe(
                self.publisher.on_frame, rate=self.publisher.rate
            )
            if self.autostart:
                self.start_session()
        self.publisher.publish_now()
        for client in self.server.get_clients().values():
            self.frame_client(client)

    def start_session(self) -> None:
        """Start the session's stepping thread (paced or resting, as :attr:`realtime` says)."""
        self.session.start(realtime=self.realtime, rest=not self.realtime)

    # ------------------------------------------------------------------ state
    def current_frame(self) -> Any:
        """The newest frame the session sent, or None before the first one."""
        return self.publisher.latest

    def current_positions(self) -> np.ndarray:
        """(n, 3) the session's newest positions (the form the server reports)."""
        return np.array(self.session.state.positions, dtype=float)

    def status(self) -> dict[str, Any]:
        """The figures of the status panel, as numbers."""
        return self.panels.status.figures()

    @property
    def syncing(self) -> bool:
        """True while this thread writes widget values (their callbacks then do nothing).

        Per thread: a user's event handled in another thread meanwhile still acts.
        """
        return bool(getattr(self._quiet, "active", False))

    @contextlib.contextmanager
    def quiet_widgets(self) -> Iterator[None]:
        """Set widget values without their callbacks acting on them."""
        outer = self.syncing
        self._quiet.active = True
        try:
            yield
        finally:
            self._quiet.active = outer

    # ------------------------------------------------------------------ one refresh path
    def _state_key(self) -> tuple:
        """What the panels show depends on: the session, its edits, the selection, the run."""
        s = self.session
        picks = tuple(self.selection.particles)
        goals = self.panels.goals
        return (
            id(s),
            s.model_version,
            len(picks),
            hash(picks),
            self.selection.spring,
            s.running,
            s.paused,
            goals.optimiser.running,
        )

    def refresh(self) -> None:
        """Show the session's state in every panel now, from this thread.

        The one way panels learn of a change: every GUI action calls it once it
        is done, and a watcher thread calls it whenever the session has applied
        an edit since (an edit, undo or redo that a running session applies
        later, an optimiser's step) or the selection or the run changed.
        """
        with self.lock:
            if self.session is None:
                return
            key = self._state_key()
            self.panels.refresh()
            self._shown_key = key

    def _refresh_loop(self) -> None:
        """Watcher thread: :meth:`refresh` whenever :meth:`_state_key` changed (10 Hz)."""
        while not self._stopped:
            self._refresh_wanted.wait(0.1)
            self._refresh_wanted.clear()
            if self._stopped:
                break
            try:
                if self.session is not None and self._state_key() != self._shown_key:
                    self.refresh()
            except Exception as exc:  # noqa: BLE001 - keep the viewer alive, say why
                self.note(f"display error: {type(exc).__name__}: {exc}")

    # ------------------------------------------------------------------ edits and messages
    def note(self, text: str) -> None:
        """Show ``text`` in the message line of the page (and keep it in :attr:`messages`)."""
        self.messages.append(text)
        del self.messages[:-50]
        self.message_md.content = access.markdown_literal(text)

    def refuse(self, client: Any, text: str) -> None:
        """Show why something was not applied: the message line and a notification."""
        self.messages.append(f"error: {text}")
        del self.messages[:-50]
        self.message_md.content = f"**Not applied:** {access.markdown_literal(text)}"
        if client is not None:
            client.add_notification("Not applied", text, color="red", auto_close_seconds=8.0)

    def edit(
        self, what: str, client: Any, fn: Callable, *args: Any, **kwargs: Any
    ) -> tuple[bool, Any]:
        """Call a session edit: (applied, its return value).

        A rejected edit (the session raises ModelError at once, before queueing
        anything) is shown in the page and changes nothing. When the session is
        not stepping, the edit is applied and drawn right away.
        """
        try:
            out = fn(*args, **kwargs)
        except (FunicularError, ValueError) as exc:
            self.refuse(client, f"{what}: {exc}")
            return False, None
        self.note(what)
        if not self.session.running:
            self.session.flush()
            self.publisher.publish_now()
        self.refresh()  # a running session applies it later: the watcher refreshes again
        return True, out
