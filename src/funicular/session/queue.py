"""The bounded queue of session edits and its validation mirror.

Every edit is checked in the caller's thread against the *shadow*: the world
as it will be once every edit queued before it has applied, so an index that
:meth:`~funicular.session.Session.add_particle` returns can be used at once.
A valid edit joins the queue; a bad one raises and changes nothing.

The queue is bounded. An edit that sets the same value of the same items as
the last edit waiting, in the same undo step (the moves of a drag, a load or
a rest length set again and again), replaces that edit instead of queuing
behind it, so a burst of them costs one slot and the undo history is the
same as if each had applied. Beyond ``limit`` waiting edits the caller
waits, up to ``timeout`` seconds, for room; then the edit is refused with a
:class:`~funicular.errors.FunicularError`.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

from ..errors import FunicularError, ModelError
from .edits import Edit, Redo, Undo, World
from .history import History

__all__ = ["EditQueue"]


class EditQueue:
    """Edits waiting to apply, in order, with the shadow world they lead to.

    Parameters
    ----------
    current : callable() -> (World, History)
        The session's world and history (read when nothing is waiting or applying).
    limit : int
        Most edits waiting at once.
    timeout : float
        Seconds a caller waits for room before the edit is refused.
    """

    def __init__(
        self, current: Callable[[], tuple[World, History]], limit: int, timeout: float
    ) -> None:
        self._current = current
        self.limit = int(limit)
        self.timeout = float(timeout)
        self._items: deque[Edit] = deque()
        self._in_flight = 0  # edits taken out and being applied
        # Two locks. ``_lock`` lets one caller at a time check an edit on the shadow (which
        # takes a model copy and a validation); ``_items_lock`` guards only the deque and
        # the count in flight, for moments. The applying thread takes just the second:
        # with one lock for both, callers submitting edits back to back held it nearly
        # all the time (a lock is not fair), and the applying thread waited tens of
        # milliseconds for every edit it took.
        self._lock = threading.Lock()
        self._items_lock = threading.Lock()
        self._room = threading.Condition(self._items_lock)  # an edit left the queue
        self._drained = threading.Condition(self._items_lock)  # nothing waits or applies
        world, history = current()
        self._shadow = world.copy()
        self._shadow_history = history.copy()

    def __len__(self) -> int:
        return len(self._items)

    @property
    def undo_steps(self) -> int:
        """Undo steps available once every waiting edit has applied."""
        with self._lock:
            self._resync()
            return len(self._shadow_history)

    @property
    def redo_steps(self) -> int:
        """Redo steps available once every waiting edit has applied."""
        with self._lock:
            self._resync()
            return len(self._shadow_history.redo_stack)

    def submit(self, edit: Edit, t: float, make_room: Callable[[], bool] | None = None) -> World:
        """Check ``edit`` on the shadow and queue it; return the shadow after it.

        ``make_room()`` is called (without the lock) when the queue is full; it
        applies waiting edits in this thread and returns True, or returns False
        when another thread applies them (then this one waits for room).
        """
        deadline = time.monotonic() + self.timeout
        with self._lock:
            while self._full(edit):
                # neither lock is held while waiting: the applying thread may need the
                # session's lock, which a thread that holds it may hold while it asks
                # this queue for its undo steps
                self._lock.release()
                try:
                    if make_room is not None and make_room():
                        continue
                    left = deadline - time.monotonic()
                    if left <= 0:
                        raise FunicularError(
                            f"{edit.name}: refused after waiting {self.timeout:g} s for room: "
                            f"{len(self._items)} edits are already waiting (the limit); "
                            "send edits more slowly or let the session step"
                        )
                    with self._items_lock:
                        if len(self._items) >= self.limit:
                            self._room.wait(min(left, 0.05))
                finally:
                    self._lock.acquire()
            self._resync()
            if isinstance(edit, (Undo, Redo)):
                return self._submit_history(edit)
            trial, change = self._check(edit, t)
            edit = edit.checked(change)
            history = self._shadow_history.copy()
            if edit.undoable:
                history.record(self._shadow, change, edit)
            with self._items_lock:
                # only this thread adds (it holds ``_lock``); the applying thread may have
                # taken the edit this one supersedes meanwhile: then it queues behind it
                if self._coalescible(edit):
                    self._items[-1] = edit  # the same undo step: the history is unchanged
                else:
                    self._items.append(edit)
            self._shadow, self._shadow_history = trial, history
            return trial

    def take(self) -> Edit | None:
        """The next edit to apply (None when none waits); call :meth:`done` after applying it."""
        with self._items_lock:
            if not self._items:
                return None
            self._in_flight += 1
            return self._items.popleft()

    def done(self) -> None:
        """The edit :meth:`take` gave has applied (or failed)."""
        with self._items_lock:
            self._in_flight -= 1
            self._room.notify()
            if not self._items and not self._in_flight:
                self._drained.notify_all()

    def wait_drained(self, timeout: float, alive: Callable[[], bool]) -> bool:
        """Wait until nothing waits or applies (or ``alive()`` turns False); True if drained."""
        deadline = time.monotonic() + timeout
        with self._items_lock:
            while (self._items or self._in_flight) and alive():
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._drained.wait(min(left, 0.05))
            return not (self._items or self._in_flight)

    # ----------------------------------------------------------- internals
    def _full(self, edit: Edit) -> bool:
        """No room for ``edit``: the limit is reached and it supersedes no waiting edit."""
        with self._items_lock:
            return len(self._items) >= self.limit and not self._coalescible(edit)

    def _resync(self) -> None:
        # nothing waits or applies: the shadow is the session's world (caller holds
        # ``_lock``, so no edit joins; with none waiting, none can be taken either)
        with self._items_lock:
            idle = not self._items and not self._in_flight
        if idle:
            world, history = self._current()
            self._shadow = world.copy()
            self._shadow_history = history.copy()

    def _check(self, edit: Edit, t: float):
        trial = self._shadow.copy()
        try:
            change = edit.check(trial, t)
        except FunicularError:
            raise
        except (ValueError, TypeError, IndexError) as exc:
            raise ModelError(f"{edit.name}: {exc}") from None
        if edit.kind == "topology":
            trial.model.validate()
        return trial, change

    def _submit_history(self, edit: Edit) -> World:
        history = self._shadow_history.copy()
        step = history.undo if isinstance(edit, Undo) else history.redo
        self._shadow = step(self._shadow)
        self._shadow_history = history
        with self._items_lock:
            self._items.append(edit)
        return self._shadow

    def _coalescible(self, edit: Edit) -> bool:
        """True when ``edit`` supersedes the last waiting edit (the same value of the same
        items, the same undo step): then it takes that one's place instead of a new one."""
        if not self._items:
            return False
        last = self._items[-1]
        try:
            key = edit.key
            return key is not None and last.key == key and last.merge == edit.merge
        except (TypeError, ValueError):
            return False
