"""Four threads editing a running session at full speed while a reader polls last_frame: no
exception, every frame consistent, steps keep coming, stop() returns in time, and replaying the
applied edits on the initial model gives the final model."""

import threading
import time

import numpy as np
import pytest

from funicular import FunicularError, ModelError
from funicular.analysis import springs_forces
from funicular.examples import grid
from funicular.io.model_file import model_document
from funicular.session import Session

N = 8  # an 8 × 8 grid hung from its inset corners


def editor(session, seed, until, counts, failures):
    """Mixed edits as fast as they go; refusals of bad indices are expected (others edit too)."""
    rng = np.random.default_rng(seed)
    model0 = grid(N, inset=1)
    n0, m0 = model0.n_particles, model0.n_springs
    supports = np.flatnonzero(model0.fixed.all(axis=1))
    accepted = refused = 0
    while time.monotonic() < until:
        model = session.model  # a snapshot: others may change it before the edit checks
        n, m = model.n_particles, model.n_springs
        pick = rng.random()
        try:
            if pick < 0.35:  # a drag
                i = int(rng.choice(supports))
                session.move_support(i, (model0.positions[i] + rng.normal(0, 0.05, 3)).tolist())
            elif pick < 0.5:
                session.set_load(int(rng.integers(n)), [0.0, 0.0, float(-rng.random())])
            elif pick < 0.6:
                s = int(rng.integers(m))
                session.set_rest_lengths(float(rng.uniform(0.9, 1.1)), springs=s)
            elif pick < 0.7:
                session.add_particle(rng.uniform(0, N, 3).tolist(), fixed=True)
            elif pick < 0.76 and n > n0:
                session.remove_particle(int(rng.integers(n0, n)))
            elif pick < 0.86:
                a, b = (int(v) for v in rng.integers(n, size=2))
                session.add_spring(a, b, stiffness=200.0)
            elif pick < 0.92 and m > m0:
                session.remove_spring(int(rng.integers(m0, m)))
            elif pick < 0.95:
                session.subdivide_spring(int(rng.integers(m)))
            elif pick < 0.98:
                session.undo()
            elif pick < 0.99:
                # bounded Newton; the saddle check's eigen-solve on these random nets can take
                # longer than the edit timeout (a stop interrupts it: see the stop tests)
                session.solve_static(max_iterations=20, check_stability=False)
            else:
                session.set_rest_lengths(scale=float(rng.uniform(0.99, 1.01)))
            accepted += 1
        except ModelError:
            refused += 1
        except BaseException as exc:  # noqa: BLE001 - the test reports any other failure
            failures.append(exc)
            return
    counts.append((accepted, refused))


def reader(session, stop, reads, failures):
    try:
        while not stop.is_set():
            frame = session.last_frame
            model = frame.model
            assert frame.state.positions.shape == (model.n_particles, 3)
            assert frame.forces.shape == (model.n_springs,)
            reads.append(1) if len(reads) < 10 else None
            if len(reads) < 10:  # now and then: the forces belong to that model and state
                np.testing.assert_allclose(
                    frame.forces, springs_forces(model, np.asarray(frame.state.positions))
                )
    except BaseException as exc:  # noqa: BLE001
        failures.append(exc)


def hammer(seconds):
    # a small batch: at most 8 edits apply between two steps, so under these editors (each
    # batch rebuilds the structure, five threads share the interpreter) steps come often
    # enough for "steps keep coming" to be measured, not drawn by chance
    session = Session(grid(N, inset=1, stiffness=1e3), dt=0.01, drag=1.0, journal=True, batch=8)
    initial = model_document(session.model)
    session.start()
    failures, counts, reads = [], [], []
    stop_reading = threading.Event()
    until = time.monotonic() + seconds
    threads = [
        threading.Thread(target=editor, args=(session, seed, until, counts, failures))
        for seed in range(4)
    ]
    watcher = threading.Thread(target=reader, args=(session, stop_reading, reads, failures))
    watcher.start()
    for t in threads:
        t.start()
    early = None  # the steps after the first third
    pending = []
    while any(t.is_alive() for t in threads):
        pending.append(session.pending)
        if early is None and time.monotonic() > until - 2 * seconds / 3:
            early = session.steps
        time.sleep(0.01)
    for t in threads:
        t.join()
    steps = session.steps
    started = time.monotonic()
    session.stop(timeout=10)
    stopping = time.monotonic() - started
    stop_reading.set()
    watcher.join(10)
    assert failures == []
    accepted = sum(a for a, _ in counts)
    print(
        f"\n{seconds} s, 4 editors: {accepted} edits accepted, "
        f"{sum(r for _, r in counts)} refused, {len(session.journal)} applied, "
        f"{steps} steps ({steps / seconds:.1f} steps/s), stop took {stopping:.2f} s, "
        f"most waiting {max(pending)}"
    )
    assert len(counts) == 4 and accepted > 0
    assert early is not None and steps > early  # steps still come in the last two thirds
    assert max(pending) <= 1000
    assert all(e.startswith("solve_static") for e in session.errors), session.errors
    session.flush()  # what was still queued at stop
    assert 0 < len(session.journal) <= accepted
    assert session.model_version == len(session.journal)
    # the final model is the initial one with the applied edits replayed in order
    assert model_document(session.replay()) == model_document(session.model)
    assert model_document(session.model) != initial


def test_four_editing_threads_for_three_seconds():
    hammer(3.0)


@pytest.mark.slow
def test_four_editing_threads_for_twenty_seconds():
    hammer(20.0)


def test_replay_needs_a_journal():
    with pytest.raises(FunicularError, match=r"^replay needs a session made with journal=True$"):
        Session(grid(3, inset=0)).replay()
