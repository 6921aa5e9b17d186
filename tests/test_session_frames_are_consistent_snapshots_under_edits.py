"""last_frame is one consistent snapshot: read from any thread while particles and springs come
and go, its state, forces and model always have the same topology."""

import threading
import time

import numpy as np

from funicular.analysis import springs_forces
from funicular.examples import grid
from funicular.session import Session


def test_reading_frames_while_particles_come_and_go_never_fails():
    session = Session(grid(6, inset=1), dt=0.01, drag=1.0)
    session.start(realtime=False)
    failures, reads = [], [0]
    done = threading.Event()

    def churn():
        try:
            while not done.is_set():
                i = session.add_particle([2.5, 2.5, -1.0])
                session.add_spring(i, 14, stiffness=100.0)
                session.remove_particle(i)
                session.flush(timeout=1)
        except BaseException as exc:  # noqa: BLE001 - reported below
            failures.append(exc)

    def read():
        try:
            while not done.is_set():
                frame = session.last_frame
                n, m = frame.model.n_particles, frame.model.n_springs
                assert frame.state.positions.shape == (n, 3) == frame.state.velocities.shape
                assert frame.forces.shape == (m,)
                if reads[0] % 500 == 0:
                    expected = springs_forces(frame.model, np.asarray(frame.state.positions))
                    np.testing.assert_array_equal(frame.forces, expected)
                reads[0] += 1
        except BaseException as exc:  # noqa: BLE001
            failures.append(exc)

    threads = [threading.Thread(target=churn), threading.Thread(target=read)]
    for t in threads:
        t.start()
    time.sleep(2.0)
    done.set()
    for t in threads:
        t.join(10)
    session.stop()
    assert failures == []
    assert reads[0] > 0 and session.model_version > 0
    frame = session.last_frame
    assert frame.model is session.model and frame.state is session.state


def test_a_frame_is_cached_until_the_next_step_or_edit():
    session = Session(grid(4, inset=1))
    first = session.last_frame
    assert session.last_frame is first
    session.step()
    second = session.last_frame
    assert second is not first and second.step == 1
    session.set_mass(5, 2.0)
    session.flush()
    assert session.last_frame.model_version == 1 and session.last_frame.model.masses[5] == 2.0
    assert second.model.masses[5] == 1.0  # an older frame keeps its own model
