"""The scene publisher: the newest session frame drawn in the browser, throttled.

The session steps in its own thread and hands every frame to
:meth:`ScenePublisher.on_frame`, which only keeps the newest one and wakes the
publisher thread. That thread draws it (springs coloured by force, supports
with a bar per restrained axis, load arrows, slack and buckling markers, the
selection, the surface, the legend) at most ``rate`` times a second and within a byte
budget shared by all tabs, so that a big net is sent less often instead of
building a backlog. What is drawn comes from the array functions of
:mod:`funicular.live.scene`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model import Model
from . import scene
from .legend import Legend

if TYPE_CHECKING:
    from .app import LiveApp

__all__ = ["ScenePublisher", "ROOT"]

ROOT = "/funicular"


class ScenePublisher:
    """The scene handles of the net and the thread that keeps them current.

    Parameters
    ----------
    app : LiveApp
        The viewer whose session, selection and view settings are drawn.
    rate : float
        Most scene updates per second.
    byte_rate : float
        Most scene bytes per second (all clients together).
    max_springs, max_points : int
        Springs / free particles drawn at most (evenly decimated above).
    """

    def __init__(
        self, app: LiveApp, *, rate: float, byte_rate: float, max_springs: int, max_points: int
    ) -> None:
        self.app = app
        self.rate = float(rate)
        self.byte_rate = float(byte_rate)
        self.max_springs = int(max_springs)
        self.max_points = int(max_points)
        self.latest: Any = None
        self.published = 0
        self.published_bytes = 0
        self.on_published: list[Callable[[Any, float], None]] = []
        self.last_shown: np.ndarray | None = None
        self.shown_springs = np.zeros(0, dtype=np.intp)
        self.shown_ends = np.zeros((0, 2), dtype=np.intp)
        self._stopping = threading.Event()
        self._new_frame = threading.Event()
        self._errors_seen = 0
        self._topology_key: tuple | None = None
        self._last_colors: np.ndarray | None = None
        self._mesh_key: tuple | None = None
        self._clouds_key: tuple | None = None
        self._build_handles()
        self.thread = threading.Thread(
            target=self._loop, name="funicular-live-publisher", daemon=True
        )

    def _build_handles(self) -> None:
        sc = self.app.server.scene
        self.springs_handle = sc.add_line_segments(
            f"{ROOT}/springs",
            np.zeros((0, 2, 3), np.float32),
            (170, 170, 170),
            thickness=3.0,
            thickness_units="screen",
        )

        def points(name: str, colour: tuple[int, int, int], size: float, shape: str):
            return sc.add_point_cloud(
                f"{ROOT}/{name}",
                np.zeros((0, 3), np.float32),
                colour,
                point_size=size,
                point_shape=shape,
                precision="float32",
                point_shading="flat",
            )

        self.particles_handle = points("particles", (60, 60, 60), 5.0, "circle")
        self.supports_handle = points("supports", (20, 20, 20), 14.0, "square")
        self.partial_handle = points("partial_supports", (230, 140, 0), 12.0, "diamond")
        self.slack_handle = points("slack", scene.SLACK_COLOR, 6.0, "circle")
        self.buckling_handle = points("buckling", scene.BUCKLING_COLOR, 8.0, "diamond")
        self.ticks_handle = sc.add_line_segments(
            f"{ROOT}/support_axes",
            np.zeros((0, 2, 3), np.float32),
            (20, 20, 20),
            thickness=4.0,
            thickness_units="screen",
            visible=False,
        )
        self.loads_handle = sc.add_line_segments(
            f"{ROOT}/loads",
            np.zeros((0, 2, 3), np.float32),
            scene.LOAD_COLOR,
            thickness=4.0,
            thickness_units="screen",
            visible=False,
        )
        self.legend = Legend(self.app.server.gui)
        self.surface_handle = None
        self._size = 1.0
        self._largest_load = 0.0

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        """Start the publisher thread."""
        self.thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the publisher thread (waits up to ``timeout`` seconds)."""
        self._stopping.set()
        self._new_frame.set()
        if self.thread.is_alive():
            self.thread.join(timeout=timeout)

    def reset(self, model: Model) -> None:
        """Forget what was drawn of the previous model; size the markers for ``model``."""
        self.latest = None
        self._errors_seen = 0
        self._topology_key = None
        self._last_colors = None
        self._mesh_key = None
        self._size_markers(model)

    def redraw_colors(self) -> None:
        """Send the spring colours with the next update even if unchanged."""
        self._last_colors = None

    def on_frame(self, frame: Any) -> None:
        """Session thread: remember the newest frame, wake the publisher."""
        self.latest = frame
        self._new_frame.set()

    def _loop(self) -> None:
        """Publisher thread: send the newest frame, throttled, until stop()."""
        app = self.app
        last = 0.0
        while not self._stopping.is_set():
            if not self._new_frame.wait(timeout=0.25):
                app.selection.send_gizmo_target()
                self.legend.flush()
                app.panels.status.update(force=False)
                continue
            self._new_frame.clear()
            if self._stopping.is_set():
                break
            try:
                app.selection.send_gizmo_target()
                sent = self.publish_now()
            except Exception as exc:  # noqa: BLE001 - keep the viewer alive, say why
                app.note(f"display error: {type(exc).__name__}: {exc}")
                sent = 0
            n_clients = max(1, len(app.server.get_clients()))
            interval = max(1.0 / self.rate, sent * n_clients / self.byte_rate)
            now = time.monotonic()
            wait = interval - (now - last)
            last = now + max(wait, 0.0)
            if wait > 0:
                self._stopping.wait(wait)

    # ------------------------------------------------------------------ drawing
    def _size_markers(self, model: Model) -> None:
        """Marker sizes (world units) from the typical spring length of ``model``."""
        lengths = model.springs_rest_lengths[np.isfinite(model.springs_rest_lengths)]
        size = float(np.median(lengths)) if len(lengths) else 0.0
        if not size > 0:
            extent = np.ptp(model.positions, axis=0) if model.n_particles else np.ones(3)
            size = max(float(np.linalg.norm(extent)) / 50.0, 1e-3)
        self.particles_handle.point_size = 0.09 * size
        self.supports_handle.point_size = 0.45 * size
        self.partial_handle.point_size = 0.5 * size
        self.slack_handle.point_size = 0.2 * size
        self.buckling_handle.point_size = 0.3 * size
        self._size = size
        self.app.selection.size_markers(size)
        draw = getattr(self.app.panels, "draw", None)
        if draw is not None:  # an empty model shows the drawing plane's grid
            draw.show_plane()

    def _topology(self, model: Model) -> None:
        """Index arrays of what is drawn; rebuilt when the topology changes."""
        ends = model.springs_ends
        key = (model.n_particles, model.n_springs, hash(ends.tobytes()), model.fixed.tobytes())
        if key == self._topology_key:
            return
        self._topology_key = key
        self.shown_springs = scene.decimation(model.n_springs, self.max_springs)
        self.shown_ends = ends[self.shown_springs]
        free = np.flatnonzero(~model.fixed.any(axis=1))
        self._shown_free = free[scene.decimation(len(free), self.max_points)]
        self._supports = np.flatnonzero(model.fixed.all(axis=1))
        self._partial = np.flatnonzero(model.fixed.any(axis=1) & ~model.fixed.all(axis=1))
        self._triangles = scene.surface_triangles(model.faces)
        self._last_colors = None
        self._mesh_key = None
        self._clouds_key = None

    def publish_now(self) -> int:
        """Draw the newest state; returns the bytes sent."""
        app = self.app
        with app.lock:
            session = app.session
            if session is None:
                return 0
            if len(session.errors) > self._errors_seen:
                for text in session.errors[self._errors_seen :]:
                    app.refuse(None, text)
                self._errors_seen = len(session.errors)
            frame = self.latest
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
            shown = scene.display_positions(model, positions, app.standing, app.standing_datum)
            self._shown_for_flags = shown
            shown_forces = -forces if app.standing else forces
            sent = self._draw_marks(shown, model)
            sent += self._draw_springs(shown, shown_forces)
            sent += self._draw_particles(shown)
            sent += app.selection.draw(shown)
            sent += self._draw_surface(shown)
            self.last_shown = shown
            self.published += 1
            self.published_bytes += sent
        now = time.time()
        for hook in list(self.on_published):
            hook(frame, now)
        app.panels.status.update(force=False)
        return sent

    def _draw_springs(self, shown: np.ndarray, shown_forces: np.ndarray) -> int:
        segments = scene.springs_segments(shown, self.shown_ends)
        self.springs_handle.points = segments
        sent = segments.nbytes
        figures = scene.force_legend(shown_forces, standing=self.app.standing)
        scales = (figures["tension_scale"], figures["compression_scale"])
        colors = scene.springs_colors(shown_forces[self.shown_springs], scales)
        sent += self._draw_flagged(shown_forces, figures)
        if self._last_colors is None or not np.array_equal(colors, self._last_colors):
            self._last_colors = colors
            both = np.repeat(colors[:, None, :], 2, axis=1)
            self.springs_handle.colors = both
            sent += both.nbytes
        return sent

    def _draw_flagged(self, shown_forces: np.ndarray, figures: dict) -> int:
        """Markers at the middle of slack members and of members that buckle; the legend."""
        shown = self._shown_for_flags
        ends = self.app.session.model.springs_ends
        sent = 0
        against = shown_forces > 0 if self.app.standing else shown_forces < 0
        flagged = ((self.slack_handle, shown_forces == 0), (self.buckling_handle, against))
        for handle, mask in flagged:
            which = np.flatnonzero(mask)
            which = which[scene.decimation(len(which), self.max_points)]
            points = (0.5 * (shown[ends[which, 0]] + shown[ends[which, 1]])).astype(np.float32)
            sent += _set_points(handle, points)
        unit = self.app.session.model.units.get("force", "")
        sent += self.legend.show(figures, unit, self._largest_load)
        return sent

    def _draw_marks(self, shown: np.ndarray, model: Model) -> int:
        """The load arrows (the largest load 3 spring lengths long), the support bars."""
        arrows, self._largest_load = scene.load_arrows(shown, model.loads, 3.0 * self._size)
        ticks = scene.support_ticks(shown, model.fixed, 1.6 * self._size)
        sent = 0
        for handle, points in ((self.loads_handle, arrows), (self.ticks_handle, ticks)):
            if len(points):
                handle.points = points
                sent += points.nbytes
            if handle.visible != bool(len(points)):
                handle.visible = bool(len(points))
        return sent

    def _draw_particles(self, shown: np.ndarray) -> int:
        clouds = (
            (self.particles_handle, self._shown_free, (110, 110, 110)),
            (self.supports_handle, self._supports, (20, 20, 20)),
            (self.partial_handle, self._partial, (230, 140, 0)),
        )
        recolor = self._clouds_key != self._topology_key
        self._clouds_key = self._topology_key
        sent = 0
        for handle, index, color in clouds:
            points = shown[index].astype(np.float32)
            if recolor:  # the colours change only with the topology
                handle.colors = np.array(color, np.uint8)  # one for all: never an empty buffer
                sent += 3
            handle.points = points
            sent += points.nbytes
        return sent

    def _draw_surface(self, shown: np.ndarray) -> int:
        if not self.app.panels.view.surface_box.value or len(self._triangles) == 0:
            if self.surface_handle is not None:
                self.surface_handle.visible = False
            return 0
        vertices = shown.astype(np.float32)
        key = self._topology_key
        if self.surface_handle is None or self._mesh_key != key:
            if self.surface_handle is not None:
                self.surface_handle.remove()
            self.surface_handle = self.app.server.scene.add_mesh_simple(
                f"{ROOT}/surface",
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


def _set_points(handle: Any, points: np.ndarray) -> int:
    """Send ``points`` to a point cloud of one colour, hidden while it has none."""
    if len(points):
        handle.points = points
    visible = bool(len(points))
    if handle.visible != visible:
        handle.visible = visible
    return points.nbytes
