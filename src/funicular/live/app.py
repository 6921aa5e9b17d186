"""The live viewer: a viser server showing a :class:`~funicular.session.Session`.

One :class:`LiveApp` owns one viser server and one session. The session steps
in its own thread; the app subscribes to its frames and a publisher thread
sends the newest one to the browser, throttled to ``rate`` updates per second
and to a byte budget (big models get fewer updates, never a growing backlog),
with the springs decimated past ``max_springs``. GUI callbacks turn into
session edits; an edit the session rejects (:class:`~funicular.errors.ModelError`)
is shown in the page and changes nothing.

The GUI and the scene are shared: every tab on the server sees the same
model, selection and controls; a tab that closes leaves the session running.
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import load_scale, particles_reactions
from ..errors import FunicularError, ModelError
from ..examples import EXAMPLES, build
from ..io.result import result_document
from ..model import Model, write_json_atomic
from ..solvers.dynamics import INTEGRATORS
from . import access, scene

__all__ = ["LiveApp", "INTEGRATORS"]

_AXES = "xyz"
_ROOT = "/funicular"


def _viser():
    try:
        import viser
    except ImportError:  # pragma: no cover - depends on the environment
        raise FunicularError("the live viewer needs viser: pip install 'funicular[live]'") from None
    return viser


def _parse_vector(text: str, what: str) -> np.ndarray:
    """Three finite numbers from ``"fx, fy, fz"`` (commas or spaces), else ModelError."""
    parts = [p for p in str(text).replace(",", " ").replace(";", " ").split() if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ModelError(f"{what} must be three numbers like '0, 0, -5', got {text!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ModelError(f"{what} must be three finite numbers like '0, 0, -5', got {text!r}")
    return np.array(values)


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
        A secret that lets a client without an ``Origin`` header (a script, not a
        browser) connect, presented as ``ws://HOST:PORT/?token=...``; browsers are
        admitted by their page's origin alone (see :mod:`funicular.live.access`).
    stop_timeout : float
        Seconds :meth:`stop` waits for the session's thread.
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
        if token is not None and not token:
            raise ModelError("the token must not be empty")
        if not rate > 0 or not byte_rate > 0:
            raise ModelError(f"rate and byte_rate must be > 0, got {rate} and {byte_rate}")
        self.rate = float(rate)
        self.byte_rate = float(byte_rate)
        self.max_springs = int(max_springs)
        self.max_points = int(max_points)
        self.source = Path(source) if source is not None else None
        self.token = token
        self.stop_timeout = float(stop_timeout)
        self.refused: list[str] = []
        self._host = host
        # the session shares the cores with this server and the browser: a parallel sparse
        # solve would wait on a descheduled thread, so the step runs on one (see
        # Integrator's factor_threads)
        self._session_options = dict(
            integrator=integrator,
            dt=dt,
            drag=drag,
            kinetic_damping=kinetic_damping,
            factor_threads=1,
        )
        self._autostart = bool(start)
        self._lock = threading.RLock()
        self._syncing = False
        self._stopping = threading.Event()
        self._new_frame = threading.Event()
        self._latest = None
        self._subscription = None
        self.session = None
        self.messages: list[str] = []
        self.published = 0
        self.published_bytes = 0
        self.on_published: list[Callable[[Any, float], None]] = []
        self.selected_particles: list[int] = []
        self.selected_spring: int | None = None
        self.standing = False
        self._dragging = False
        self._gizmo_target: tuple | None = None
        self._last_colors: np.ndarray | None = None
        self._last_status = 0.0
        self._rate_clock: tuple[float, int] | None = None
        self.steps_per_second = 0.0

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._guard_connections()
        self.server.scene.set_up_direction("+z")
        self._build_gui()
        self._build_scene_handles()
        self.server.on_client_connect(self._on_connect)
        self.server.scene.on_click()(self._on_scene_click)
        self.server.scene.on_click(modifier="shift")(self._on_scene_shift_click)
        self.open_model(model, positions=positions, label=None, source=self.source)
        self._publisher = threading.Thread(
            target=self._publish_loop, name="funicular-live-publisher", daemon=True
        )
        self._publisher.start()

    # ------------------------------------------------------------------ life cycle
    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        """The page's address."""
        host = self.server.get_host()
        host = "127.0.0.1" if host in access.WILDCARD_HOSTS else host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/"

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
        if reason is not None:
            self.refused.append(reason)
            del self.refused[:-50]
            await connection.close(1008, reason.encode()[:120].decode(errors="ignore"))

    def stop(self) -> bool:
        """Stop the session, the publisher and the server (idempotent).

        Returns True when the session's thread ended within ``stop_timeout``
        seconds (else it is left to die with the process: it is a daemon).
        """
        if self._stopping.is_set():
            return not self._session_alive()
        self._stopping.set()
        self._new_frame.set()
        self._close_session()
        self._publisher.join(timeout=5.0)
        self.server.stop()
        return not self._session_alive()

    def _session_alive(self) -> bool:
        s = self.session
        return s is not None and (s.running or s.paused)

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
        session = Session(model, **self._session_options)
        with self._lock:
            self._close_session()
            self.session = session
            self._initial_model = model
            g = np.asarray(model.gravity, dtype=float)
            gnorm = float(np.linalg.norm(g))
            self._gravity_direction = g / gnorm if gnorm > 0 else np.array([0.0, 0.0, -1.0])
            self._gravity0 = gnorm
            self._length_scale = 1.0
            self._stiffness_scale = 1.0
            self.selected_particles = []
            self.selected_spring = None
            self._topology_key = None
            self._set_source(source, label)
            self._errors_seen = 0
            self._latest = None
            self._last_colors = None
            self._rate_clock = None
            self._sync_global_widgets()
            self._sync_selection_widgets()
            self._reset_mesh()
            self._size_markers(model)
            eye, target = scene.camera_framing(model.positions)
            self.server.initial_camera.position = tuple(eye)
            self.server.initial_camera.look_at = tuple(target)
            if label is not None:
                self._note(f"opened {label}")
            self._subscription = session.subscribe(self._on_frame, rate=self.rate)
            if self._autostart:
                session.start()
        self._publish_now()
        for client in self.server.get_clients().values():
            self._frame_client(client)

    # ------------------------------------------------------------------ frames
    def _on_frame(self, frame: Any) -> None:
        """Session thread: remember the newest frame, wake the publisher."""
        self._latest = frame
        self._new_frame.set()

    def _publish_loop(self) -> None:
        """Publisher thread: send the newest frame, throttled, until stop()."""
        last = 0.0
        while not self._stopping.is_set():
            if not self._new_frame.wait(timeout=0.25):
                self._send_gizmo_target()
                self._maybe_status(force=False)
                continue
            self._new_frame.clear()
            if self._stopping.is_set():
                break
            try:
                self._send_gizmo_target()
                sent = self._publish_now()
            except Exception as exc:  # noqa: BLE001 - keep the viewer alive, say why
                self._note(f"display error: {type(exc).__name__}: {exc}")
                sent = 0
            n_clients = max(1, len(self.server.get_clients()))
            interval = max(1.0 / self.rate, sent * n_clients / self.byte_rate)
            now = time.monotonic()
            wait = interval - (now - last)
            last = now + max(wait, 0.0)
            if wait > 0:
                self._stopping.wait(wait)

    def current_frame(self) -> Any:
        """The newest frame the session sent, or None before the first one."""
        return self._latest

    def current_positions(self) -> np.ndarray:
        """(n, 3) the session's newest positions (the form the server reports)."""
        return np.array(self.session.state.positions, dtype=float)

    def _topology(self, model: Model) -> None:
        """Index arrays of what is drawn; rebuilt when the topology changes."""
        ends = model.springs_ends
        key = (model.n_particles, model.n_springs, hash(ends.tobytes()), model.fixed.tobytes())
        if key == self._topology_key:
            return
        self._topology_key = key
        self._shown_springs = scene.decimation(model.n_springs, self.max_springs)
        self._shown_ends = ends[self._shown_springs]
        free = np.flatnonzero(~model.fixed.any(axis=1))
        self._shown_free = free[scene.decimation(len(free), self.max_points)]
        self._supports = np.flatnonzero(model.fixed.all(axis=1))
        self._partial = np.flatnonzero(model.fixed.any(axis=1) & ~model.fixed.all(axis=1))
        self._triangles = scene.surface_triangles(model.faces)
        self._last_colors = None
        self._mesh_key = None
        self._clouds_key = None

    def _publish_now(self) -> int:
        """Draw the newest state; returns the bytes sent."""
        with self._lock:
            session = self.session
            if session is None:
                return 0
            if len(session.errors) > self._errors_seen:
                for text in session.errors[self._errors_seen :]:
                    self._error(None, text)
                self._errors_seen = len(session.errors)
            frame = self._latest
            model = session.model
            state = frame.state if frame is not None else session.state
            positions = np.asarray(state.positions, dtype=float)
            if positions.shape[0] != model.n_particles:
                return 0  # the model changed after this frame; the next one will fit
            forces = None
            if frame is not None and len(frame.forces) == model.n_springs:
                forces = np.asarray(frame.forces, dtype=float)
            if forces is None:
                from ..analysis import springs_forces

                forces = springs_forces(model, positions)
            self._topology(model)
            shown = scene.display_positions(model, positions, self.standing)
            shown_forces = -forces if self.standing else forces
            segments = scene.springs_segments(shown, self._shown_ends)
            sent = 0
            self.springs_handle.points = segments
            sent += segments.nbytes
            colors = scene.springs_colors(shown_forces[self._shown_springs])
            if self._last_colors is None or not np.array_equal(colors, self._last_colors):
                self._last_colors = colors
                both = np.repeat(colors[:, None, :], 2, axis=1)
                self.springs_handle.colors = both
                sent += both.nbytes
            clouds = (
                (self.particles_handle, self._shown_free, (110, 110, 110)),
                (self.supports_handle, self._supports, (20, 20, 20)),
                (self.partial_handle, self._partial, (230, 140, 0)),
            )
            recolor = self._clouds_key != self._topology_key
            self._clouds_key = self._topology_key
            for handle, index, color in clouds:
                points = shown[index].astype(np.float32)
                handle.points = points
                sent += points.nbytes
                if recolor:  # the colours change only with the topology
                    handle.colors = np.tile(np.array([color], np.uint8), (len(points), 1))
                    sent += len(points) * 3
            sent += self._draw_selection(shown)
            sent += self._draw_surface(shown)
            self._last_shown = shown
            self.published += 1
            self.published_bytes += sent
        now = time.time()
        for hook in list(self.on_published):
            hook(frame, now)
        self._maybe_status(force=False)
        return sent

    def _draw_selection(self, shown: np.ndarray) -> int:
        picks = [i for i in self.selected_particles if i < len(shown)]
        pts = shown[picks].astype(np.float32).reshape(-1, 3)
        self.selection_handle.points = pts
        self.selection_handle.colors = np.tile(np.array([[255, 200, 0]], np.uint8), (len(pts), 1))
        s = self.selected_spring
        model = self.session.model
        if s is not None and s < model.n_springs:
            seg = scene.springs_segments(shown, model.springs_ends[[s]])
            self.selected_spring_handle.points = seg
            self.selected_spring_handle.visible = True
        else:
            self.selected_spring_handle.visible = False
        if picks and model.fixed[picks[-1]].any() and not self._dragging:
            self.gizmo.position = tuple(float(v) for v in shown[picks[-1]])
            self.gizmo.visible = True
        elif not picks or not model.fixed[picks[-1]].any():
            self.gizmo.visible = False
        return pts.nbytes

    def _reset_mesh(self) -> None:
        self._mesh_key = None

    def _draw_surface(self, shown: np.ndarray) -> int:
        if not self.surface_box.value or len(self._triangles) == 0:
            if getattr(self, "surface_handle", None) is not None:
                self.surface_handle.visible = False
            return 0
        vertices = shown.astype(np.float32)
        key = self._topology_key
        if getattr(self, "surface_handle", None) is None or self._mesh_key != key:
            if getattr(self, "surface_handle", None) is not None:
                self.surface_handle.remove()
            self.surface_handle = self.server.scene.add_mesh_simple(
                f"{_ROOT}/surface",
                vertices=vertices,
                faces=self._triangles.astype(np.uint32),
                color=(200, 200, 215),
                opacity=0.55,
                side="double",
                flat_shading=False,
            )
            self._mesh_key = key
        else:
            self.surface_handle.vertices = vertices
            self.surface_handle.visible = True
        return vertices.nbytes

    # ------------------------------------------------------------------ status
    def status(self) -> dict[str, Any]:
        """The figures of the status panel, as numbers."""
        session = self.session
        frame = self._latest
        model = session.model
        state = frame.state if frame is not None else session.state
        positions = np.asarray(state.positions, dtype=float)
        if positions.shape[0] != model.n_particles:
            positions = np.asarray(session.state.positions, dtype=float)
        forces = np.asarray(frame.forces, dtype=float) if frame is not None else np.zeros(0)
        if len(forces) != model.n_springs:
            from ..analysis import springs_forces

            forces = springs_forces(model, positions)
        reactions = particles_reactions(model, positions).sum(axis=0)
        loads = model.external_forces.sum(axis=0)
        axis = int(np.argmax(np.abs(self._gravity_direction)))
        heights = positions[:, axis] * -np.sign(self._gravity_direction[axis] or -1.0)
        return {
            "time": float(state.time),
            "step": int(frame.step) if frame is not None else 0,
            "steps_per_second": float(self.steps_per_second),
            "kinetic_energy": float(frame.kinetic_energy) if frame is not None else 0.0,
            "relative_residual": float(frame.relative_residual) if frame is not None else math.nan,
            "max_speed": float(frame.max_speed) if frame is not None else 0.0,
            "max_tension": float(forces.max(initial=0.0)),
            "max_compression": float(max(0.0, -forces.min(initial=0.0))),
            "reactions": reactions,
            "loads": loads,
            "balance": float(np.linalg.norm(reactions + loads) / load_scale(model)),
            "lowest": float(heights.min(initial=0.0)),
            "settled": bool(frame.settled) if frame is not None else False,
            "running": bool(session.running),
            "particles": model.n_particles,
            "springs": model.n_springs,
            "shown_springs": len(getattr(self, "_shown_springs", ())),
        }

    def _maybe_status(self, force: bool) -> None:
        now = time.monotonic()
        if not force and now - self._last_status < 0.25:
            return
        self._last_status = now
        frame = self._latest
        if frame is not None:
            clock = (now, int(frame.step))
            if self._rate_clock is not None and now > self._rate_clock[0]:
                dt = now - self._rate_clock[0]
                if dt >= 0.5:
                    self.steps_per_second = (clock[1] - self._rate_clock[1]) / dt
                    self._rate_clock = clock
            else:
                self._rate_clock = clock
        try:
            s = self.status()
        except Exception:  # noqa: BLE001 - a model swap in between; the next tick shows it
            return
        force_unit = access.markdown_literal(self.session.model.units.get("force", ""))
        r, w = s["reactions"], s["loads"]
        shown = f" (showing {s['shown_springs']:,})" if s["shown_springs"] < s["springs"] else ""
        state = "settled" if s["settled"] else ("running" if s["running"] else "paused")
        self.status_md.content = "\n".join(
            [
                f"**{state}** · t = {s['time']:.3f} s · step {s['step']} · "
                f"{s['steps_per_second']:.0f} steps/s",
                "",
                f"kinetic energy {s['kinetic_energy']:.4g} · residual {s['relative_residual']:.3g}",
                "",
                f"max tension {s['max_tension']:.4g} {force_unit} · "
                f"max compression {s['max_compression']:.4g} {force_unit}",
                "",
                f"reactions Σ ({r[0]:.4g}, {r[1]:.4g}, {r[2]:.4g}) vs loads Σ "
                f"({w[0]:.4g}, {w[1]:.4g}, {w[2]:.4g}) · balance {s['balance']:.2g}",
                "",
                f"lowest point {s['lowest']:.4g} · {s['particles']:,} particles · "
                f"{s['springs']:,} springs{shown}",
            ]
        )

    # ------------------------------------------------------------------ messages
    def _note(self, text: str) -> None:
        self.messages.append(text)
        del self.messages[:-50]
        self.message_md.content = access.markdown_literal(text)

    def _error(self, client: Any, text: str) -> None:
        self.messages.append(f"error: {text}")
        del self.messages[:-50]
        self.message_md.content = f"**Not applied:** {access.markdown_literal(text)}"
        if client is not None:
            client.add_notification("Not applied", text, color="red", auto_close_seconds=8.0)

    def _edit(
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
            self._error(client, f"{what}: {exc}")
            return False, None
        self._note(what)
        if not self.session.running:
            self.session.flush()
            self._publish_now()
        return True, out

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False)
        self.message_md = gui.add_markdown("Drag a support, click a particle or a spring.")
        with gui.add_folder("Status"):
            self.status_md = gui.add_markdown("starting…")
        with gui.add_folder("Run"):
            self.play_button = gui.add_button("Pause", icon=None)
            self.step_button = gui.add_button("Step")
            self.reset_button = gui.add_button("Reset")
            self.undo_button = gui.add_button("Undo")
            self.solve_button = gui.add_button("Solve now")
            self.integrator_dd = gui.add_dropdown(
                "Integrator", INTEGRATORS, initial_value="implicit"
            )
            self.dt_number = gui.add_number("Time step", 1 / 30, step=0.001)
        with gui.add_folder("Loads and lengths"):
            self.gravity_slider = gui.add_slider(
                "Gravity", min=0.0, max=30.0, step=0.01, initial_value=9.81
            )
            self.length_slider = gui.add_slider(
                "Length scale", min=0.5, max=2.0, step=0.01, initial_value=1.0
            )
            self.stiffness_number = gui.add_number("Stiffness scale", 1.0, step=0.1)
            self.damping_number = gui.add_number("Damping", 0.0, step=0.1)
            self.drag_number = gui.add_number("Drag", 0.0, step=0.1)
        with gui.add_folder("View", expand_by_default=False):
            self.standing_box = gui.add_checkbox("Standing (inverted)", False)
            self.surface_box = gui.add_checkbox("Surface", False)
            self.frame_button = gui.add_button("Frame model")
        with gui.add_folder("Selection"):
            self.selection_md = gui.add_markdown(
                "Nothing selected. Shift-click a second particle to connect."
            )
            self.fix_boxes = [gui.add_checkbox(f"Fixed {a}", False, disabled=True) for a in _AXES]
            self.load_text = gui.add_text("Load (fx, fy, fz)", "0, 0, 0", disabled=True)
            self.load_button = gui.add_button("Apply load", disabled=True)
            self.mass_number = gui.add_number("Mass", 1.0, step=0.1, disabled=True)
            self.mass_button = gui.add_button("Apply mass", disabled=True)
            self.rest_number = gui.add_number("Rest length", 1.0, step=0.01, disabled=True)
            self.rest_button = gui.add_button("Apply rest length", disabled=True)
            self.k_number = gui.add_number("Stiffness", 1.0, step=1.0, disabled=True)
            self.k_button = gui.add_button("Apply stiffness", disabled=True)
            self.delete_button = gui.add_button("Delete spring", disabled=True)
            self.connect_button = gui.add_button("Connect picked particles", disabled=True)
            self.clear_button = gui.add_button("Clear selection")
        with gui.add_folder("Model", expand_by_default=False):
            self.model_dd = gui.add_dropdown(
                "Open", ("(current)", *EXAMPLES), initial_value="(current)"
            )
            self.upload_button = gui.add_upload_button(
                "Open model file", mime_type="application/json"
            )
            self.result_button = gui.add_button("Download result JSON")
            self.model_button = gui.add_button("Download model JSON")
            self.save_button = gui.add_button("Save to file", disabled=True)
            self.source_md = gui.add_markdown("")
            self._add_export_controls(gui)
        self._wire_gui()

    def _add_export_controls(self, gui: Any) -> None:
        """A format dropdown and a download button for the export formats."""
        from ..io.exporters import FORMATS

        names = tuple(FORMATS)
        self.export_dd = gui.add_dropdown("Export format", names, initial_value=names[0])
        self.export_button = gui.add_button("Download export")

    def _wire_gui(self) -> None:
        def guard(fn: Callable) -> Callable:
            def callback(event: Any) -> None:
                if self._syncing:
                    return
                fn(event)

            return callback

        self.play_button.on_click(guard(lambda e: self.toggle_play(e.client)))
        self.step_button.on_click(guard(lambda e: self.step(e.client)))
        self.reset_button.on_click(guard(lambda e: self.reset(e.client)))
        self.undo_button.on_click(guard(lambda e: self.undo(e.client)))
        self.solve_button.on_click(
            guard(
                lambda e: self._edit("solved to equilibrium", e.client, self.session.solve_static)
            )
        )
        self.integrator_dd.on_update(guard(lambda e: self.set_integrator(e.client)))
        self.dt_number.on_update(guard(lambda e: self.set_integrator(e.client)))
        self.gravity_slider.on_update(
            guard(lambda e: self.set_gravity(self.gravity_slider.value, e.client))
        )
        self.length_slider.on_update(
            guard(lambda e: self.set_length_scale(self.length_slider.value, e.client))
        )
        self.stiffness_number.on_update(
            guard(lambda e: self.set_stiffness_scale(self.stiffness_number.value, e.client))
        )
        self.damping_number.on_update(
            guard(lambda e: self.set_damping(self.damping_number.value, e.client))
        )
        self.drag_number.on_update(guard(lambda e: self.set_drag(self.drag_number.value, e.client)))
        self.standing_box.on_update(guard(lambda e: self.set_standing(self.standing_box.value)))
        self.surface_box.on_update(guard(lambda e: self._publish_now()))
        self.frame_button.on_click(
            guard(lambda e: self._frame_client(e.client) if e.client else None)
        )
        for axis, box in enumerate(self.fix_boxes):
            box.on_update(
                guard(
                    lambda e, axis=axis: self.set_fixed_axis(
                        axis, self.fix_boxes[axis].value, e.client
                    )
                )
            )
        self.load_button.on_click(guard(lambda e: self.apply_load(self.load_text.value, e.client)))
        self.mass_button.on_click(
            guard(lambda e: self.apply_mass(self.mass_number.value, e.client))
        )
        self.rest_button.on_click(
            guard(lambda e: self.apply_rest_length(self.rest_number.value, e.client))
        )
        self.k_button.on_click(guard(lambda e: self.apply_stiffness(self.k_number.value, e.client)))
        self.delete_button.on_click(guard(lambda e: self.delete_spring(e.client)))
        self.connect_button.on_click(guard(lambda e: self.connect_picked(e.client)))
        self.clear_button.on_click(guard(lambda e: self.select(None)))
        self.model_dd.on_update(guard(lambda e: self.open_example(self.model_dd.value, e.client)))
        self.upload_button.on_upload(
            guard(lambda e: self.open_upload(self.upload_button.value, e.client))
        )
        self.result_button.on_click(guard(lambda e: self.download_result(e.client)))
        self.model_button.on_click(guard(lambda e: self.download_model(e.client)))
        self.save_button.on_click(guard(lambda e: self.save_model(e.client)))
        self.export_button.on_click(
            guard(lambda e: self.download_export(self.export_dd.value, e.client))
        )

    def _sync_global_widgets(self) -> None:
        self._syncing = True
        try:
            opts = self._session_options
            self.integrator_dd.value = opts["integrator"]
            self.dt_number.value = float(opts["dt"])
            self.gravity_slider.value = round(self._gravity0, 2)
            self.length_slider.value = 1.0
            self.stiffness_number.value = 1.0
            self.damping_number.value = 0.0
            self.drag_number.value = float(opts["drag"])
            self.play_button.label = "Pause" if self._autostart else "Play"
        finally:
            self._syncing = False

    def _sync_selection_widgets(self) -> None:
        model = self.session.model
        picks = [i for i in self.selected_particles if i < model.n_particles]
        s = self.selected_spring if (self.selected_spring or 0) < model.n_springs else None
        self._syncing = True
        try:
            particle = picks[-1] if picks else None
            for axis, box in enumerate(self.fix_boxes):
                box.disabled = particle is None
                box.value = bool(model.fixed[particle, axis]) if particle is not None else False
            for w in (self.load_text, self.load_button, self.mass_number, self.mass_button):
                w.disabled = particle is None
            if particle is not None:
                self.load_text.value = ", ".join(f"{v:g}" for v in model.loads[particle])
                self.mass_number.value = float(model.masses[particle])
            for w in (
                self.rest_number,
                self.rest_button,
                self.k_number,
                self.k_button,
                self.delete_button,
            ):
                w.disabled = s is None
            if s is not None:
                self.rest_number.value = float(model.springs_rest_lengths[s])
                self.k_number.value = float(model.springs_k[s])
            self.connect_button.disabled = len(picks) != 2
        finally:
            self._syncing = False
        lines = []
        if picks:
            p = self.current_positions()[picks[-1]]
            axes = (
                "".join(a for a, f in zip(_AXES, model.fixed[picks[-1]], strict=True) if f)
                or "free"
            )
            lines.append(
                f"particle **{picks[-1]}** ({axes}) at ({p[0]:.3g}, {p[1]:.3g}, {p[2]:.3g}), "
                f"mass {model.masses[picks[-1]]:.4g}"
            )
            if len(picks) == 2:
                lines.append(f"picked pair: {picks[0]} – {picks[1]}")
        if s is not None:
            i, j = model.springs_ends[s]
            lines.append(
                f"spring **{s}** ({i}–{j}), rest length {model.springs_rest_lengths[s]:.4g}, "
                f"stiffness {model.springs_k[s]:.4g}"
            )
        self.selection_md.content = "\n\n".join(lines) or (
            "Nothing selected. Click a particle or spring; shift-click a second particle "
            "to connect."
        )

    def _size_markers(self, model: Model) -> None:
        """Marker sizes (world units) from the typical spring length of ``model``."""
        lengths = model.springs_rest_lengths[np.isfinite(model.springs_rest_lengths)]
        size = float(np.median(lengths)) if len(lengths) else 0.0
        if not size > 0:
            extent = np.ptp(model.positions, axis=0) if model.n_particles else np.ones(3)
            size = max(float(np.linalg.norm(extent)) / 50.0, 1e-3)
        self.particles_handle.point_size = 0.12 * size
        self.supports_handle.point_size = 0.45 * size
        self.partial_handle.point_size = 0.5 * size
        self.selection_handle.point_size = 0.7 * size
        self.gizmo.scale = max(2.0 * size, 1e-3)

    def _build_scene_handles(self) -> None:
        sc = self.server.scene
        empty_seg = np.zeros((0, 2, 3), np.float32)
        empty_pts = np.zeros((0, 3), np.float32)
        self.springs_handle = sc.add_line_segments(
            f"{_ROOT}/springs", empty_seg, (170, 170, 170), thickness=3.0, thickness_units="screen"
        )

        def points(name: str, colour: tuple[int, int, int], size: float, shape: str):
            return sc.add_point_cloud(
                f"{_ROOT}/{name}",
                empty_pts,
                colour,
                point_size=size,
                point_shape=shape,
                precision="float32",
                point_shading="flat",
            )

        self.particles_handle = points("particles", (60, 60, 60), 5.0, "circle")
        self.supports_handle = points("supports", (20, 20, 20), 14.0, "square")
        self.partial_handle = points("partial_supports", (230, 140, 0), 12.0, "diamond")
        self.selection_handle = points("selection", (255, 200, 0), 18.0, "circle")
        self.selected_spring_handle = sc.add_line_segments(
            f"{_ROOT}/selected_spring",
            np.zeros((1, 2, 3), np.float32),
            (255, 200, 0),
            thickness=6.0,
            thickness_units="screen",
            visible=False,
        )
        self.surface_handle = None
        self.gizmo = sc.add_transform_controls(
            f"{_ROOT}/gizmo", scale=1.0, disable_rotations=True, visible=False, depth_test=False
        )
        self.gizmo.on_update(self._on_gizmo)

    # ------------------------------------------------------------------ edits
    def toggle_play(self, client: Any = None) -> None:
        """Pause a running session, or run a paused (or not yet started) one."""
        s = self.session
        if s.running:
            s.pause()
            self.play_button.label = "Play"
            self._note("paused")
        else:
            if s.paused:
                s.resume()
            else:
                s.start()
            self.play_button.label = "Pause"
            self._note("running")

    def step(self, client: Any = None) -> None:
        """One time step (pausing a running session first)."""
        if self.session.running:
            self.toggle_play(client)
        self._edit("step", client, self.session.step, 1)

    def reset(self, client: Any = None) -> None:
        """Back to the start: the model as opened, at rest."""
        self._edit("reset to the start", client, self.session.reset)
        self._gravity0 = float(np.linalg.norm(self._initial_model.gravity))
        self._length_scale = self._stiffness_scale = 1.0
        autostart, self._autostart = (
            self._autostart,
            bool(self.session.running),
        )
        self._sync_global_widgets()
        self._autostart = autostart
        self._sync_selection_widgets()

    def undo(self, client: Any = None) -> None:
        """Undo the last edit."""
        self._edit("undone", client, self.session.undo)
        self._sync_selection_widgets()

    def set_integrator(self, client: Any = None) -> None:
        """Apply the integrator dropdown and the time step box."""
        name, dt = self.integrator_dd.value, float(self.dt_number.value)
        ok, _ = self._edit(
            f"integrator {name}, dt {dt:g}", client, self.session.set_integrator, name, dt=dt
        )
        if ok:
            self._session_options.update(integrator=name, dt=dt)

    def set_damping(self, c: float, client: Any = None) -> None:
        """Damping coefficient of every spring."""
        self._edit(f"damping {float(c):g}", client, self.session.set_damping, float(c))

    def set_drag(self, c: float, client: Any = None) -> None:
        """Viscous drag on every particle."""
        ok, _ = self._edit(f"drag {float(c):g}", client, self.session.set_drag, float(c))
        if ok:
            self._session_options["drag"] = float(c)

    def set_gravity(self, magnitude: float, client: Any = None) -> None:
        """Gravity of ``magnitude`` along the model's gravity direction."""
        g = float(magnitude)
        if not math.isfinite(g) or g < 0:
            self._error(client, f"gravity must be a finite number >= 0, got {magnitude!r}")
            return
        self._edit(
            f"gravity {g:g}", client, self.session.set_gravity, tuple(self._gravity_direction * g)
        )

    def set_length_scale(self, factor: float, client: Any = None) -> None:
        """All rest lengths ``factor`` times those of the model as opened."""
        f = float(factor)
        if not math.isfinite(f) or f <= 0:
            self._error(client, f"length scale must be > 0, got {factor!r}")
            return
        ratio = f / self._length_scale
        ok, _ = self._edit(
            f"rest lengths × {f:g}", client, self.session.set_rest_lengths, scale=ratio
        )
        if ok:
            self._length_scale = f

    def set_stiffness_scale(self, factor: float, client: Any = None) -> None:
        """All stiffnesses ``factor`` times those of the model as opened."""
        f = float(factor)
        if not math.isfinite(f) or f <= 0:
            self._error(client, f"stiffness scale must be > 0, got {factor!r}")
            return
        ratio = f / self._stiffness_scale
        ok, _ = self._edit(f"stiffness × {f:g}", client, self.session.set_stiffness, scale=ratio)
        if ok:
            self._stiffness_scale = f

    def set_standing(self, standing: bool) -> None:
        """Show the hanging form or its inversion (the standing form)."""
        self.standing = bool(standing)
        self._last_colors = None
        self._publish_now()

    def _particle(self, client: Any) -> int | None:
        model = self.session.model
        picks = [i for i in self.selected_particles if i < model.n_particles]
        if not picks:
            self._error(client, "select a particle first")
            return None
        return picks[-1]

    def set_fixed_axis(self, axis: int, fixed: bool, client: Any = None) -> None:
        """Fix or release the selected particle along one axis."""
        i = self._particle(client)
        if i is None:
            return
        mask = [a == axis for a in range(3)]
        fn = self.session.fix if fixed else self.session.release
        word = "fixed" if fixed else "released"
        self._edit(f"particle {i} {word} in {_AXES[axis]}", client, fn, i, axes=mask)
        self._sync_selection_widgets()

    def apply_load(self, text: str, client: Any = None) -> None:
        """Point load on the selected particle from ``"fx, fy, fz"``."""
        i = self._particle(client)
        if i is None:
            return
        try:
            force = _parse_vector(text, f"the load on particle {i}")
        except ModelError as exc:
            self._error(client, str(exc))
            return
        self._edit(f"load on particle {i}", client, self.session.set_load, i, tuple(force))
        self._sync_selection_widgets()

    def apply_mass(self, mass: float, client: Any = None) -> None:
        """Mass of the selected particle."""
        i = self._particle(client)
        if i is not None:
            self._edit(f"mass of particle {i}", client, self.session.set_mass, i, float(mass))
            self._sync_selection_widgets()

    def _spring(self, client: Any) -> int | None:
        s = self.selected_spring
        if s is None or s >= self.session.model.n_springs:
            self._error(client, "select a spring first")
            return None
        return s

    def apply_rest_length(self, length: float, client: Any = None) -> None:
        """Rest length of the selected spring."""
        s = self._spring(client)
        if s is not None:
            self._edit(
                f"rest length of spring {s}",
                client,
                self.session.set_rest_lengths,
                float(length),
                springs=[s],
            )
            self._sync_selection_widgets()

    def apply_stiffness(self, k: float, client: Any = None) -> None:
        """Stiffness of the selected spring."""
        s = self._spring(client)
        if s is not None:
            self._edit(
                f"stiffness of spring {s}",
                client,
                self.session.set_stiffness,
                float(k),
                springs=[s],
            )
            self._sync_selection_widgets()

    def delete_spring(self, client: Any = None) -> None:
        """Remove the selected spring."""
        s = self._spring(client)
        if s is not None:
            ok, _ = self._edit(f"spring {s} deleted", client, self.session.remove_spring, s)
            if ok:
                self.selected_spring = None
            self._sync_selection_widgets()

    def connect_picked(self, client: Any = None) -> None:
        """A new spring between the two picked particles (rest length: their distance)."""
        picks = self.selected_particles[-2:]
        if len(picks) != 2:
            self._error(client, "pick two particles (click one, shift-click another)")
            return
        i, j = picks
        k = float(np.median(self.session.model.springs_k)) if self.session.model.n_springs else 1e4
        ok, s = self._edit(
            f"spring added between {i} and {j}", client, self.session.add_spring, i, j, stiffness=k
        )
        if ok and s is not None:
            self.selected_spring = int(s)
        self._sync_selection_widgets()

    def select(
        self, particle: int | None = None, *, spring: int | None = None, add: bool = False
    ) -> None:
        """Select a particle (``add``: as the second of a pair) or a spring; None clears."""
        if particle is None and spring is None:
            self.selected_particles, self.selected_spring = [], None
        elif particle is not None:
            particle = int(particle)
            picks = self.selected_particles[-1:] if add else []
            self.selected_particles = [*picks, particle]
            if not add:
                self.selected_spring = None
        else:
            self.selected_spring = int(spring)
            self.selected_particles = []
        self._sync_selection_widgets()
        self._publish_now()

    def click(
        self, origin: Sequence[float], direction: Sequence[float], *, add: bool = False
    ) -> None:
        """Select what the ray from a click hits: a particle first, else a spring, else nothing."""
        shown = getattr(self, "_last_shown", None)
        model = self.session.model
        if shown is None or len(shown) != model.n_particles:
            shown = scene.display_positions(model, self.current_positions(), self.standing)
        i = scene.pick_particle(origin, direction, shown)
        if i is not None:
            self.select(i, add=add)
            return
        if add:
            return
        s = scene.pick_spring(origin, direction, shown, model.springs_ends)
        self.select(None, spring=s) if s is not None else self.select(None)

    def _on_scene_click(self, event: Any) -> None:
        self.click(event.ray_origin, event.ray_direction)

    def _on_scene_shift_click(self, event: Any) -> None:
        self.click(event.ray_origin, event.ray_direction, add=True)

    def _on_gizmo(self, event: Any) -> None:
        """A gizmo drag moves the selected support.

        Updates the session has not caught up with are coalesced (a slow step
        must not queue a backlog of moves, nor fill the undo history with
        them): the newest waits until the queue drains. The end of a drag
        always applies at once.
        """
        phase = getattr(event, "phase", "update")
        self._dragging = phase != "end"
        picks = self.selected_particles
        if not picks:
            return
        target = (picks[-1], np.asarray(self.gizmo.position, dtype=float), event.client)
        if phase != "end" and self.session.pending > 0:
            self._gizmo_target = target  # sent by the publisher once the queue drains
            return
        self._gizmo_target = None
        self.move_support(*target)

    def _send_gizmo_target(self) -> None:
        target = self._gizmo_target
        if target is not None and self.session.pending == 0:
            self._gizmo_target = None
            self.move_support(*target)

    def move_support(self, i: int, shown_position: Sequence[float], client: Any = None) -> None:
        """Move support ``i`` to where the gizmo shows it (mirrored back when standing)."""
        p = np.asarray(shown_position, dtype=float).copy()
        if self.standing:
            model = self.session.model
            mirrored = scene.display_positions(model, self.current_positions(), True)
            axis = int(np.argmax(np.abs(model.gravity))) if np.any(model.gravity) else 2
            ref = 0.5 * (mirrored[i, axis] + self.current_positions()[i, axis])
            p[axis] = 2.0 * ref - p[axis]
        try:
            self.session.move_support(int(i), tuple(p))
        except (FunicularError, ValueError) as exc:
            self._error(client, f"moving support {i}: {exc}")
            return
        if not self.session.running and not self.session.paused:
            self.session.flush()  # no stepping thread: show the move now

    # ------------------------------------------------------------------ models and files
    def open_example(self, name: str, client: Any = None) -> None:
        """Open a built-in example by name (the dropdown)."""
        if name == "(current)":
            return
        try:
            self.open_model(build(name), label=f"example {name}")
        except FunicularError as exc:
            self._error(client, f"opening {name}: {exc}")

    def open_upload(self, uploaded: Any, client: Any = None) -> None:
        """Open an uploaded model or result file."""
        from ..io.result import RESULT_FORMAT, _from_result_document

        name = getattr(uploaded, "name", "upload")
        try:
            try:
                doc = json.loads(bytes(uploaded.content).decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ModelError(f"not a JSON file ({exc})") from None
            if isinstance(doc, dict) and doc.get("format") == RESULT_FORMAT:
                model, positions, _ = _from_result_document(doc)
            else:
                model, positions = Model.from_dict(doc), None
            self.open_model(model, positions=positions, label=name)
        except FunicularError as exc:
            self._error(client, f"opening {name}: {exc}")

    def result_document(self) -> dict[str, Any]:
        """The result file document of the current live state."""
        model = self.session.model
        frame = self._latest
        state = self.session.state
        res = scene.live_result(
            model,
            state.positions,
            settled=bool(frame.settled) if frame is not None else False,
            steps=int(frame.step) if frame is not None else 0,
            time=float(state.time),
        )
        return result_document(model, res)

    def _file_stem(self) -> str:
        name = self.session.model.name or "model"
        return "".join(c if c.isalnum() or c in "-_." else "-" for c in name).strip("-") or "model"

    def download_result(self, client: Any = None) -> bytes:
        """Send the result JSON to ``client`` (returns the bytes)."""
        data = (json.dumps(self.result_document(), indent=1, allow_nan=False) + "\n").encode()
        if client is not None:
            client.send_file_download(f"{self._file_stem()}-result.json", data)
        self._note("result JSON sent")
        return data

    def download_model(self, client: Any = None) -> bytes:
        """Send the edited model file to ``client`` (returns the bytes)."""
        data = (json.dumps(self.session.model.to_dict(), indent=1, allow_nan=False) + "\n").encode()
        if client is not None:
            client.send_file_download(f"{self._file_stem()}.json", data)
        self._note("model JSON sent")
        return data

    def _set_source(self, source: str | Path | None, label: str | None) -> None:
        """Remember the current model's file (None: none) and show it by the Save button."""
        self.source = Path(source).resolve() if source is not None else None
        self._source_label = label or "this model"
        self.save_button.disabled = self.source is None
        if self.source is not None:
            where = access.markdown_literal(str(self.source))
            self.source_md.content = f"Save to file writes {where}."
        else:
            self.source_md.content = (
                f"{access.markdown_literal(self._source_label)} was not opened from a file: "
                "Save to file is off; Download model JSON keeps it."
            )

    def save_model(self, client: Any = None) -> Path | None:
        """Write the edited model to the file it was opened from (atomically).

        Only the file the *current* model came from: after opening an example or
        an upload there is none, and nothing is written.
        """
        if self.source is None:
            self._error(
                client,
                f"{self._source_label} was not opened from a file, so Save to file has "
                "nowhere to write; use Download model JSON",
            )
            return None
        try:
            write_json_atomic(self.source, self.session.model.to_dict())
        except OSError as exc:
            self._error(client, f"saving {self.source}: {exc.strerror or exc}")
            return None
        self._note(f"saved to {self.source}")
        if client is not None:
            client.add_notification("Saved", f"wrote {self.source}", auto_close_seconds=5.0)
        return self.source

    def download_export(self, fmt: str, client: Any = None) -> dict[str, bytes]:
        """Send the current form in export format ``fmt`` (standing when the view is).

        Returns ``{file name: bytes}`` of what was sent (CSV sends two files);
        a format whose optional dependency is missing is reported in the page.
        """
        import tempfile

        from ..io.exporters import export, format_for

        try:
            chosen = format_for(fmt)
            with tempfile.TemporaryDirectory(prefix="funicular-live-") as folder:
                suffix = "-standing" if self.standing else ""
                target = Path(folder) / f"{self._file_stem()}{suffix}{chosen.suffix}"
                paths = export(
                    chosen.name,
                    target,
                    self.session.model,
                    self.current_positions(),
                    standing=self.standing,
                )
                files = {path.name: path.read_bytes() for path in paths}
        except FunicularError as exc:
            self._error(client, f"export {fmt}: {exc}")
            return {}
        if client is not None:
            for name, data in files.items():
                client.send_file_download(name, data)
        self._note(f"{chosen.name} export sent: " + ", ".join(files))
        return files

    # ------------------------------------------------------------------ clients
    def _frame_client(self, client: Any) -> None:
        eye, target = scene.camera_framing(self.current_positions())
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(eye)
        client.camera.look_at = tuple(target)

    def _on_connect(self, client: Any) -> None:
        self._frame_client(client)
