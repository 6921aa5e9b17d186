"""The background thread of a session: stop and pause flags, and real-time pacing.

The thread steps while it holds the session's lock; between steps it applies a
bounded batch of waiting edits, so stepping goes on while edits keep arriving.
While paused it lets the lock go and applies edits as they come. With
``realtime`` it waits so that simulated time keeps pace with the clock, and
applies edits that arrive while it waits. With ``rest`` it stops stepping once
the form has settled (resting) and takes up stepping again when an edit arrives.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from ..errors import FunicularError

__all__ = ["Runner"]


class Runner:
    """The flags and clock of one background thread (started by :meth:`start`)."""

    def __init__(self) -> None:
        self.thread: threading.Thread | None = None
        self.stop_requested = False
        self.paused = False
        self.idle = False  # the thread is waiting, paused
        self.realtime = True
        self.rest = False  # stop stepping while settled, until an edit arrives
        self.resting = False  # the thread is waiting, settled
        self._wake = threading.Condition(threading.Lock())
        self._clock = (0.0, 0.0)  # (wall clock, simulated time) when pacing (re)started

    @property
    def alive(self) -> bool:
        thread = self.thread
        return thread is not None and thread.is_alive()

    @property
    def here(self) -> bool:
        """True when called from the background thread itself."""
        return self.thread is threading.current_thread()

    def refuse(self, what: str) -> None:
        """Raise if the thread is stepping (not paused) and this is another thread."""
        if self.alive and not self.here and not self.paused:
            raise FunicularError(
                f"cannot {what}: the session is running in the background; pause() or stop() it"
            )

    def start(self, target: Callable[[], None], realtime: bool, rest: bool = False) -> None:
        self.stop_requested = False
        self.paused = False
        self.realtime = bool(realtime)
        self.rest = bool(rest)
        self.thread = threading.Thread(target=target, name="funicular-session", daemon=True)
        self.thread.start()

    def notify(self) -> None:
        """Wake the thread (an edit arrived, a flag changed)."""
        with self._wake:
            self._wake.notify_all()

    def request_stop(self) -> None:
        self.stop_requested = True
        self.notify()

    def join(self, timeout: float | None) -> bool:
        """Wait for the thread to end; True when it has (or none was started)."""
        thread = self.thread
        if thread is None or thread is threading.current_thread():
            return thread is None
        thread.join(timeout)
        return not thread.is_alive()

    def wait_idle(self, timeout: float) -> None:
        """After a pause request, wait for the step in progress to end."""
        if not self.alive or self.here:
            return
        deadline = time.monotonic() + timeout
        while self.alive and not self.idle and time.monotonic() < deadline:
            time.sleep(0.001)

    def restart_clock(self, sim_time: float) -> None:
        self._clock = (time.monotonic(), sim_time)

    def hold_while_paused(self, lock: threading.RLock, apply: Callable[[], None], pending) -> bool:
        """While paused, let ``lock`` go and ``apply()`` edits as they come; True if it paused."""
        if not self.paused:
            return False
        lock.release()
        self.idle = True
        try:
            while self.paused and not self.stop_requested:
                with self._wake:
                    if self.paused and not self.stop_requested and not pending():
                        self._wake.wait(0.1)
                if pending() and not self.stop_requested:
                    with lock:
                        apply()
        finally:
            lock.acquire()
            self.idle = False
        return True

    def rest_until_edit(self, lock: threading.RLock, apply: Callable[[], None], pending) -> None:
        """Settled: let ``lock`` go until an edit arrives (applied here), a pause or a stop."""
        lock.release()
        self.resting = True
        try:
            while not self.paused and not self.stop_requested:
                with self._wake:
                    if not pending() and not self.paused and not self.stop_requested:
                        self._wake.wait(0.1)
                if pending() and not self.stop_requested:
                    with lock:
                        apply()
                    return
        finally:
            lock.acquire()
            self.resting = False

    def pace(self, sim_time: float, apply: Callable[[], None], pending) -> None:
        """Wait until the clock catches up with ``sim_time``, applying edits meanwhile."""
        if not self.realtime or self.stop_requested:
            return
        start_wall, start_sim = self._clock
        if sim_time < start_sim:  # reset rewound time
            self.restart_clock(sim_time)
            return
        deadline = start_wall + (sim_time - start_sim)
        now = time.monotonic()
        if now - deadline > 0.5:  # fell behind: do not try to catch up
            self.restart_clock(sim_time)
            return
        while not self.stop_requested and not self.paused:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            if pending():
                apply()
                continue
            with self._wake:
                if not pending() and not self.stop_requested and not self.paused:
                    self._wake.wait(left)
