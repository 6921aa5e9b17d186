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
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FunicularError, ModelError
from ..model import Model
from ..solvers.dynamics import INTEGRATORS
from . import access, panels, scene
from .files import ModelFiles
from .publish import ScenePublisher
from .selection import Selection

__all__ = ["LiveApp", "INTEGRATORS"]


def _viser():
    try:
        import viser
    except ImportError:  # pragma: no cover - depends on the environment
        raise FunicularError("the live viewer needs viser: pip install 'funicular[live]'") from None
    return viser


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
    integrator, dt, drag, kinetic_damping
        Passed to the :class:`~funicular.session.Session`.
    start : bool
        Start the session's stepping thread at once (paused otherwise).
    token : str, optional
        A secret every client must present (``ws://HOST:PORT/?token=...``; the
        page at :attr:`url` does). Without one, browsers are admitted by their
        page's origin alone and clients without an ``Origin`` not at all (see
        :mod:`funicular.live.access`).
    stop_timeout : float
        Seconds :meth:`stop` waits for the session's thread.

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
        integrator: str = "implicit",
        dt: float = 1 / 30,
        drag: float = 0.0,
        kinetic_damping: bool = False,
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
        self.session_options: dict[str, Any] = dict(
            integrator=integrator,
            dt=dt,
            drag=drag,
            kinetic_damping=kinetic_damping,
            factor_threads=1,
        )
        self.autostart = bool(start)
        self.lock = threading.RLock()
        self.syncing = False
        self.standing = False
        self.session = None
        self.initial_model: Model | None = None
        self.messages: list[str] = []
        self._subscription = None
        self._stopped = False

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._guard_connections()
        self.server.scene.set_up_direction("+z")
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False)
        self.message_md = gui.add_markdown("Drag a support, click a particle or a spring.")
        self.files = ModelFiles(self)
        self.panels = panels.build(self)
        self.publisher = ScenePublisher(
            self, rate=rate, byte_rate=byte_rate, max_springs=max_springs, max_points=max_points
        )
        self.selection = Selection(self)
        self.server.on_client_connect(self.frame_client)
        self.open_model(model, positions=positions, label=None, source=source)
        self.publisher.start()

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
            self.server.stop()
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
        eye, target = scene.camera_framing(self.current_positions())
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(eye)
        client.camera.look_at = tuple(target)

    # ------------------------------------------------------------------ life cycle
    def stop(self) -> bool:
        """Stop the session, the publisher and the server (idempotent).

        Returns True when the session's thread ended within ``stop_timeout``
        seconds (else it is left to die with the process: it is a daemon).
        """
        if not self._stopped:
            self._stopped = True
            self.publisher.stop(timeout=5.0)
            self._close_session()
            self.server.stop()
        s = self.session
        return s is None or not (s.running or s.paused)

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
            model.positions = positions.copy()
        model.validate()
        session = Session(model, **self.session_options)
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
                session.start()
        self.publisher.publish_now()
        for client in self.server.get_clients().values():
            self.frame_client(client)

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

    @contextlib.contextmanager
    def quiet_widgets(self) -> Iterator[None]:
        """Set widget values without their callbacks acting on them."""
        self.syncing = True
        try:
            yield
        finally:
            self.syncing = False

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
        return True, out
