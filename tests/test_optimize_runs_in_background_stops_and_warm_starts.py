"""The optimiser reports every iteration, stops on request with its best point, warm-starts."""

import threading

import numpy as np

from funicular.design import loss_and_gradient, optimize
from funicular.examples import cable_net

GOALS = {
    "format": "funicular-goals",
    "version": 1,
    "parameters": [{"kind": "force_density", "springs": "all", "min": 0.1}],
    "goals": [{"kind": "force", "springs": {"group": "boundary"}, "target": 20.0},
              {"kind": "length", "springs": {"group": "interior"}, "target": 1.0}],
}  # fmt: skip


def test_callback_sees_every_iteration_and_can_stop():
    model = cable_net(7)
    steps = []

    def callback(step):
        steps.append(step)
        return step.iteration >= 5

    result = optimize(model, GOALS, callback=callback)
    assert [s.iteration for s in steps] == [1, 2, 3, 4, 5]
    assert result.stopped and not result.converged and result.iterations == 5
    assert result.loss <= result.loss_initial
    assert steps[-1].positions.shape == (model.n_particles, 3)
    assert np.isclose(result.loss, min(s.loss for s in steps))


def test_a_stop_flag_from_another_thread_keeps_the_best_so_far():
    model = cable_net(9)
    stop = threading.Event()
    seen = []

    def callback(step):
        seen.append(step.loss)
        if step.iteration == 20:
            stop.set()  # as a GUI's Stop button would, from its own thread

    box = {}
    worker = threading.Thread(
        target=lambda: box.update(result=optimize(model, GOALS, callback=callback, stop=stop))
    )
    worker.start()
    worker.join(timeout=120)
    result = box["result"]
    assert result.stopped and "stopped by the caller" in result.reason
    assert result.loss == min(seen) < result.loss_initial
    # the returned model is the best point's: its loss (the same goals, scaled by the
    # start's mean force) is the one reported
    again, _ = loss_and_gradient(result.model, result.design)
    assert np.isclose(again, result.loss, rtol=1e-9)


def test_warm_start_continues_where_the_last_run_stopped():
    model = cable_net(7)
    first = optimize(model, GOALS, max_iterations=15)
    resumed = optimize(model, GOALS, warm_start=first, max_iterations=5)
    assert np.isclose(resumed.loss_initial, first.loss, rtol=1e-12)
    assert resumed.loss <= first.loss
    # the optimised model is a start too (its design keeps the first start's scales)
    cold = optimize(first.model, first.design, max_iterations=5)
    assert np.isclose(cold.loss_initial, first.loss, rtol=1e-9)
    # going on from the first run keeps its scales even where the goals are compiled anew
    again = optimize(first.model, GOALS, warm_start=first, max_iterations=5)
    assert np.isclose(again.loss_initial, first.loss, rtol=1e-9)
    assert all(b <= a for a, b in zip(again.history, again.history[1:], strict=False))


def test_loss_and_gradient_for_a_users_own_optimiser():
    model = cable_net(5)
    loss, gradient = loss_and_gradient(model, GOALS)
    assert gradient.shape == (model.n_springs,) and loss > 0
    p = model.springs_force_density.copy()
    h = 1e-6
    p[3] += h
    up, _ = loss_and_gradient(model, GOALS, p)
    p[3] -= 2 * h
    down, _ = loss_and_gradient(model, GOALS, p)
    assert np.isclose(gradient[3], (up - down) / (2 * h), rtol=1e-6)
