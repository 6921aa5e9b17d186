"""What is selected in the viewer, how a click picks it, the grab handle and the gizmo.

One selection is shared by every tab: particles (the last two a picked pair,
for *Connect*; shift-click and a shift-drag box add more) or one spring. A
click's ray picks the nearest particle, else the nearest spring
(:func:`~funicular.live.scene.pick_particle`, :func:`~funicular.live.scene.pick_spring`).

The selected particle, free or a support, shows a grab handle: a transform
gizmo of a fixed size on screen (its arrows move along an axis, its squares in
a plane). Dragging it grabs the particle, as Kangaroo's grab does: a free
particle is pinned for the drag and follows the pointer while the net keeps
relaxing, and is released on mouse-up; a support moves with it and stays where
it is dropped. Every move goes through the session; one drag is one undo
step. With *Snap to grid* on, a move ends on the drawing grid
(:func:`~funicular.live.scene.snap`).
"""

from __future__ import annotations

import concurrent.futures
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..analysis import vertical_axis
from ..errors import FunicularError
from . import scene
from .publish import ROOT

if TYPE_CHECKING:
    from .app import LiveApp

__all__ = ["Selection"]

_HIGHLIGHT = (255, 200, 0)
_HANDLE_PIXELS = 110.0  # the grab gizmo's size on screen
_MOST = 100_000  # particles selected at most


class Selection:
    """The selected particles and spring, their highlight and the drag gizmo.

    Attributes
    ----------
    particles : list of int
        The selected particles, the last picked last (the last two are the pair
        *Connect* joins); shift-click adds one, a shift-drag box adds those inside.
    spring : int or None
        The selected spring.
    """

    def __init__(self, app: LiveApp) -> None:
        self.app = app
        self.particles: list[int] = []
        self.spring: int | None = None
        self._dragging = False
        self._gizmo_target: tuple | None = None
        sc = app.server.scene
        self.particles_handle = sc.add_point_cloud(
            f"{ROOT}/selection",
            np.zeros((0, 3), np.float32),
            _HIGHLIGHT,
            point_size=18.0,
            point_shape="circle",
            precision="float32",
            point_shading="flat",
        )
        self.spring_handle = sc.add_line_segments(
            f"{ROOT}/selected_spring",
            np.zeros((1, 2, 3), np.float32),
            _HIGHLIGHT,
            thickness=6.0,
            thickness_units="screen",
            visible=False,
        )
        self.gizmo = sc.add_transform_controls(
            f"{ROOT}/gizmo",
            scale=_HANDLE_PIXELS,
            line_width=4.0,
            fixed=True,
            disable_rotations=True,
            visible=False,
            depth_test=False,
        )
        #: Gizmo events run here one at a time, in the order the page sent them.
        self._grabs = concurrent.futures.ThreadPoolExecutor(1, "funicular-live-grab")
        self.grab: dict | None = None
        self.grabs = 0  # grabs ended

        async def on_update(event: Any) -> None:  # async: viser keeps the phases in order
            self._grabs.submit(self._in_order, event)

        self.gizmo.on_update(on_update)
        #: Called with (origin, direction, client) when a click hits nothing; one that
        #: returns True has used the click (the Draw folder places a particle).
        self.on_empty_click: list = []
        sc.on_click()(
            lambda event: self.click(
                event.ray_origin, event.ray_direction, client=getattr(event, "client", None)
            )
        )
        sc.on_click(modifier="shift")(
            lambda event: self.click(event.ray_origin, event.ray_direction, add=True)
        )
        sc.on_rect_select(modifier="shift")(self.on_rect)

    def clear(self) -> None:
        """Select nothing (without redrawing: for a model swap)."""
        self.particles, self.spring = [], None

    def size_markers(self, size: float) -> None:
        """Scale the highlight to the net's typical spring length (the gizmo keeps its pixels)."""
        self.particles_handle.point_size = 0.3 * size

    def particle(self) -> int | None:
        """The selected particle (the last picked), if it is still in the model."""
        n = self.app.session.model.n_particles
        picks = [i for i in self.particles if i < n]
        return picks[-1] if picks else None

    def picks(self) -> list[int]:
        """The picked particles still in the model."""
        n = self.app.session.model.n_particles
        return [i for i in self.particles if i < n]

    def current_spring(self) -> int | None:
        """The selected spring, if it is still in the model."""
        s = self.spring
        return s if s is not None and s < self.app.session.model.n_springs else None

    def select(
        self, particle: int | None = None, *, spring: int | None = None, add: bool = False
    ) -> None:
        """Select a particle (``add``: one more, the last two a pair) or a spring; None clears."""
        if particle is None and spring is None:
            self.clear()
        elif particle is not None:
            particle = int(particle)
            picks = self.particles[-(_MOST - 1) :] if add else []
            self.particles = [*picks, particle]
            if not add:
                self.spring = None
        else:
            self.spring = int(spring)
            self.particles = []
        self.app.refresh()  # every panel shows the new selection
        self.app.publisher.publish_now()

    def select_many(self, particles: Sequence[int], *, add: bool = False) -> None:
        """Select several particles at once (a box, a typed list); ``add`` keeps the others."""
        chosen = [int(i) for i in particles]
        kept = [i for i in self.particles if i not in set(chosen)] if add else []
        self.particles = [*kept, *chosen][-_MOST:]
        self.spring = None
        self.app.refresh()  # every panel shows the new selection
        self.app.publisher.publish_now()

    def on_rect(self, event: Any) -> None:
        """Shift-drag a box: add the particles drawn inside it to the selection."""
        from .drawing import particles_in_rect

        app = self.app
        shown = app.publisher.last_shown
        if shown is None or len(shown) != app.session.model.n_particles:
            shown = scene.display_positions(
                app.session.model, app.current_positions(), app.standing, app.standing_datum
            )
        cam = event.client.camera
        inside = particles_in_rect(
            shown, cam.position, cam.wxyz, cam.fov, cam.aspect, event.screen_min, event.screen_max
        )
        self.select_many(inside, add=True)
        app.note(f"{len(inside)} particles boxed; {len(self.particles)} selected")

    def click(
        self,
        origin: Sequence[float],
        direction: Sequence[float],
        *,
        add: bool = False,
        client: Any = None,
    ) -> None:
        """Select what the ray from a click hits: a particle first, else a spring, else nothing.

        A click that hits nothing goes to :attr:`on_empty_click` first.
        """
        app = self.app
        shown = app.publisher.last_shown
        model = app.session.model
        if shown is None or len(shown) != model.n_particles:
            shown = scene.display_positions(
                model, app.current_positions(), app.standing, app.standing_datum
            )
        i = scene.pick_particle(origin, direction, shown)
        if i is not None:
            self.select(i, add=add)
            return
        if add:
            return
        s = scene.pick_spring(origin, direction, shown, model.springs_ends)
        if s is None and any(hook(origin, direction, client) for hook in self.on_empty_click):
            return
        self.select(None, spring=s) if s is not None else self.select(None)

    def draw(self, shown: np.ndarray) -> int:
        """Highlight the selection at the drawn positions; returns the bytes sent."""
        picks = [i for i in self.particles if i < len(shown)]
        pts = shown[picks].astype(np.float32).reshape(-1, 3)
        if len(pts):  # one colour for all (an empty colour buffer is a page error)
            self.particles_handle.points = pts
        if self.particles_handle.visible != bool(len(pts)):
            self.particles_handle.visible = bool(len(pts))
        model = self.app.session.model
        s = self.spring
        if s is not None and s < model.n_springs:
            self.spring_handle.points = scene.springs_segments(shown, model.springs_ends[[s]])
            self.spring_handle.visible = True
        else:
            self.spring_handle.visible = False
        if picks and not self._dragging:  # while dragged, the page moves the gizmo itself
            self.gizmo.position = tuple(float(v) for v in shown[picks[-1]])
        if self.gizmo.visible != bool(picks):
            self.gizmo.visible = bool(picks)
        return pts.nbytes

    # ------------------------------------------------------------------ grab
    def _in_order(self, event: Any) -> None:
        """A gizmo event, in the grab thread (so the whole drag is one undo step)."""
        try:
            with self.app.lock:
                self.on_gizmo(event)
        except Exception as exc:  # noqa: BLE001 - keep the viewer alive, say why
            self.app.refuse(getattr(event, "client", None), f"grab: {type(exc).__name__}: {exc}")

    def grab_start(self, client: Any = None) -> None:
        """Grab the selected particle: a free one is pinned (on its free axes) for the drag."""
        app = self.app
        self._grab_close()
        i = self.particle()
        if i is None:
            return
        session = app.session
        free = ~session.model.fixed[i]
        step = session.undo_step()  # the whole drag is one undo step (this thread's edits)
        step.__enter__()
        self.grab = {"particle": i, "free": free.copy(), "step": step, "session": session}
        if free.any():
            ok, _ = app.edit(f"particle {i} grabbed", client, session.fix, i, axes=list(free))
            if not ok:
                self._grab_close()

    def grab_end(self, client: Any = None) -> None:
        """Release the grabbed particle on the axes it was free on; it relaxes from there."""
        grab = self.grab
        if grab is None:
            return
        i, free = grab["particle"], grab["free"]
        if free.any() and grab["session"] is self.app.session:
            self.app.edit(f"particle {i} released", client, self.app.session.release, i,
                          axes=list(free))  # fmt: skip
        self._grab_close()
        self.grabs += 1

    def _grab_close(self) -> None:
        grab, self.grab = self.grab, None
        if grab is not None:
            grab["step"].__exit__(None, None, None)

    def snapped(self, position: Sequence[float]) -> np.ndarray:
        """``position`` on the drawing grid when *Snap to grid* is on, else as it is."""
        panel = getattr(self.app.panels, "selection", None)
        step = panel.snap_step() if panel is not None else 0.0
        origin = (0.0, 0.0, panel.plane_height()) if panel is not None else (0.0, 0.0, 0.0)
        return scene.snap(position, step, origin)

    def mirror(self, axes: str, client: Any = None) -> None:
        """Add to the selection the mirror images of the selected particles (x, y or xy)."""
        app = self.app
        picks = list(dict.fromkeys(self.picks()))
        if not picks:
            app.refuse(client, "select particles to mirror first")
            return
        model = app.session.model
        shown = app.publisher.last_shown
        if shown is None or len(shown) != model.n_particles:
            shown = scene.display_positions(
                model, app.current_positions(), app.standing, app.standing_datum
            )
        lengths = model.springs_rest_lengths[np.isfinite(model.springs_rest_lengths)]
        typical = float(np.median(lengths)) if len(lengths) else 1.0
        tolerance = 0.25 * typical if typical > 0 else 1e-6
        mirrors, unmatched = scene.mirror_particles(shown, picks, axes, tolerance)
        self.select_many([*picks, *mirrors])
        text = f"mirrored in {axes}: {len(self.particles)} selected"
        if unmatched:
            text += f"; no particle within {tolerance:.3g} of the mirror of {unmatched[:5]}"
        app.note(text)

    # ------------------------------------------------------------------ the gizmo
    def on_gizmo(self, event: Any) -> None:
        """A gizmo drag grabs the selected particle and moves it (see the module's text).

        Updates the session has not caught up with are coalesced (a slow step
        must not queue a backlog of moves, nor fill the undo history with
        them): the newest waits until the queue drains. The end of a drag
        always applies at once, then lets a grabbed free particle go.
        """
        phase = getattr(event, "phase", "update")
        self._dragging = phase != "end"
        if not self.particles:
            return
        if phase == "start" or self.grab is None:
            self.grab_start(event.client)
        target = (self.particles[-1], self.snapped(self.gizmo.position), event.client)
        if phase != "end" and self.app.session.pending > 0:
            self._gizmo_target = target  # sent once the queue drains
            return
        self._gizmo_target = None
        self.move_support(*target)
        if phase == "end":
            self._gizmo_target = None
            self.grab_end(event.client)
            self.app.publisher.publish_now()

    def send_gizmo_target(self) -> None:
        """Apply the newest coalesced gizmo move once the session's queue is empty.

        Called by the publisher; the move itself runs in the grab thread, with the
        drag's other edits.
        """
        if self._gizmo_target is not None and self.app.session.pending == 0:
            try:
                self._grabs.submit(self._send_target).result(timeout=30.0)
            except (RuntimeError, concurrent.futures.TimeoutError):  # stopping, or stuck
                return

    def _send_target(self) -> None:
        with self.app.lock:
            target = self._gizmo_target
            if target is not None and self.app.session.pending == 0:
                self._gizmo_target = None
                self.move_support(*target)

    def stop(self) -> None:
        """End the grab thread (for the viewer's stop)."""
        self._grabs.shutdown(wait=False, cancel_futures=True)

    def move_support(self, i: int, shown_position: Sequence[float], client: Any = None) -> None:
        """Move support ``i`` to where the gizmo shows it (mirrored back when standing)."""
        app = self.app
        session = app.session
        p = np.asarray(shown_position, dtype=float).copy()
        if app.standing:
            model = session.model
            positions = app.current_positions()
            mirrored = scene.display_positions(model, positions, True, app.standing_datum)
            axis = vertical_axis(model)
            ref = 0.5 * (mirrored[i, axis] + positions[i, axis])
            p[axis] = 2.0 * ref - p[axis]
        try:
            session.move_support(int(i), tuple(p))
        except (FunicularError, ValueError) as exc:
            app.refuse(client, f"moving support {i}: {exc}")
            return
        if not session.running and not session.paused:
            session.flush()  # no stepping thread: show the move now
