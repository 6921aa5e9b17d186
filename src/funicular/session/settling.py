"""The drag that brings a net to rest soonest: critical damping of its lowest mode.

A particle-spring net released from its drawn form swings about its equilibrium
in its lowest mode most slowly; viscous drag ``c`` on every particle (force per
unit speed) damps a mode of angular frequency ω on particles of mass m by the
ratio ζ = c / (2 m ω), and ζ = 1 (critical) ends its swing soonest. The lowest
mode is estimated from the model's masses, stiffnesses and loads alone, with no
eigen-solve:

- the elastic mode: a net ``L`` springs across (its span over the median rest
  length) of median stiffness k̄ and mean free mass m̄ has ω_e = (π / L) √(k̄ / m̄),
  the lowest mode of a string of ``L`` such springs held at both ends;
- the pendulum mode: gravity g, plus the mean point load on a free particle over
  m̄, swings a hanging net of span ``S`` at ω_g = π √(g / S), the lowest mode of a
  chain of that length hanging from its ends;

ω₁ = min(ω_e, ω_g) (ω_e where nothing pulls), and the drag is c = 2 m̄ ω₁.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Model

__all__ = ["lowest_mode", "settling_drag"]


def lowest_mode(model: Model) -> float:
    """The estimated angular frequency ω₁ (rad/s) of ``model``'s lowest mode (module rule).

    0 when nothing can move (no free particle with mass, no spring).

    >>> from funicular.examples.nets import grid_net
    >>> round(lowest_mode(grid_net(20, 20, supports="corners", stiffness=1e4)), 3)
    2.257
    """
    free = ~model.fixed.all(axis=1) & (model.masses > 0)
    if not free.any() or model.n_springs == 0:
        return 0.0
    mass = float(model.masses[free].mean())
    extent = np.ptp(model.positions, axis=0) if model.n_particles > 1 else np.zeros(3)
    rest = model.springs_rest_lengths[np.isfinite(model.springs_rest_lengths)]
    rest = rest[rest > 0]
    typical = float(np.median(rest)) if len(rest) else 0.0
    span = float(extent.max())
    if not span > 0:
        span = typical if typical > 0 else 1.0
    k = model.springs_k[np.isfinite(model.springs_k) & (model.springs_k > 0)]
    modes = []
    if len(k):
        across = max(span / typical, 1.0) if typical > 0 else 1.0
        modes.append(math.pi / across * math.sqrt(float(np.median(k)) / mass))
    loads = np.linalg.norm(model.loads[free], axis=1).mean() if len(model.loads) else 0.0
    pull = float(np.linalg.norm(model.gravity)) + float(loads) / mass
    if pull > 0:
        modes.append(math.pi * math.sqrt(pull / span))
    return min(modes) if modes else 0.0


def settling_drag(model: Model) -> float:
    """Drag on every particle that damps ``model``'s lowest mode critically: 2 m̄ ω₁.

    >>> from funicular.examples.nets import grid_net
    >>> round(settling_drag(grid_net(20, 20, supports="corners", stiffness=1e4)), 3)
    4.515
    """
    free = ~model.fixed.all(axis=1) & (model.masses > 0)
    if not free.any():
        return 0.0
    return 2.0 * float(model.masses[free].mean()) * lowest_mode(model)
