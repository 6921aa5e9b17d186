"""Topology operations of a model: each returns a new, independent model.

A new model (arrays copied) leaves the one it came from as it was, so an undo
history can keep the models before an edit, and the session's edits and the
remedies share one subdivision, one removal and one selection of springs.
:class:`~funicular.model.Model` inherits these operations.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._model_checks import check_model, check_springs
from ._validate import index as _index_value
from ._validate import norms
from ._validate import number as _number_value
from .elements import carry_elements
from .errors import ModelError
from .operations import Axes, Behavior, particle_values, spring_values

if TYPE_CHECKING:
    from .model import Model

__all__ = ["TopologyOperations"]


class TopologyOperations:
    """``select_springs``, ``without_particle``, ``with_particle``, ``with_spring``,
    ``subdivided``: the operations that change which particles and springs a model has."""

    def select_springs(self, keep: Any) -> Model:
        """A copy with only the springs ``keep`` selects, in their order.

        Parameters
        ----------
        keep : (m,) bool or sequence of int
            A mask over the springs or the indices of the springs to keep
            (each at most once).

        >>> from funicular.examples import chain
        >>> chain(4).select_springs([0, 3]).n_springs
        2
        """
        mask = np.asarray(keep)
        if mask.dtype == bool:
            if mask.shape != (self.n_springs,):
                raise ModelError(
                    f"select_springs: the mask must have shape ({self.n_springs},), "
                    f"got {mask.shape}"
                )
            rows = np.flatnonzero(mask)
        else:
            rows = np.array([_index_value(s, "select_springs: spring") for s in keep], np.int64)
            for s in rows:
                self._check_spring(int(s))
            if len(np.unique(rows)) != len(rows):
                raise ModelError("select_springs: a spring is selected more than once")
        values = {name: getattr(self, name)[rows].copy() for name in self._SPRING_ARRAYS}
        defaulted = getattr(self, "_rest_defaulted", None)
        if defaulted is not None and len(defaulted) == self.n_springs:
            values["_rest_defaulted"] = defaulted[rows].copy()
        return self._assigned(**values)

    def without_particle(self, i: int) -> Model:
        """A copy without particle ``i`` and the springs and faces that meet it.

        Particles and springs after the removed ones shift down, keeping their order.

        >>> from funicular.examples import chain
        >>> m = chain(4).without_particle(2)
        >>> m.n_particles, m.n_springs, m.springs_ends.tolist()
        (4, 2, [[0, 1], [2, 3]])
        """
        self._check_particle(i)
        i = _index_value(i, "particle")
        out = self.select_springs(~(self.springs_ends == i).any(axis=1))
        keep = np.arange(self.n_particles) != i
        values = {name: getattr(out, name)[keep] for name in self._PARTICLE_ARRAYS}
        values["springs_ends"] = out.springs_ends - (out.springs_ends > i)
        values["faces"] = [tuple(v - (v > i) for v in f) for f in self.faces if i not in f]
        out = out._assigned(**values)
        mapping = np.where(keep, np.cumsum(keep) - 1, -1)
        return carry_elements(self, out, mapping, f"without_particle {i}")

    def with_particle(
        self,
        position: Sequence[float],
        *,
        mass: float = 1.0,
        fixed: Axes = False,
        load: Sequence[float] | None = None,
    ) -> Model:
        """A copy with one more particle (the last); arguments as
        :meth:`ModelBuilder.add_particle <funicular.builder.ModelBuilder.add_particle>`.

        >>> from funicular.examples import chain
        >>> chain(4).with_particle([0, 1, 0], fixed="z").fixed[-1].tolist()
        [False, False, True]
        """
        p = particle_values(self.n_particles, position, mass=mass, fixed=fixed, load=load)
        out = self._assigned(
            positions=np.vstack([self.positions, p.position[None, :]]),
            masses=np.append(self.masses, p.mass),
            fixed=np.vstack([self.fixed, p.fixed[None, :]]),
            loads=np.vstack([self.loads, p.load[None, :]]),
        )
        check_model(out)  # its extent, weight and load
        return out

    def with_spring(
        self,
        i: int,
        j: int,
        *,
        stiffness: float | None = None,
        EA: float | None = None,
        rest_length: float | None = None,
        force_density: float | None = None,
        damping: float = 0.0,
        behavior: Behavior | str | int = "elastic",
        group: str = "",
    ) -> Model:
        """A copy with one more spring (the last); arguments as
        :meth:`ModelBuilder.add_spring <funicular.builder.ModelBuilder.add_spring>`.

        >>> from funicular.examples import chain
        >>> chain(4).with_spring(0, 2, stiffness=10.0).springs_ends[-1].tolist()
        [0, 2]
        """
        s = self.n_springs
        v = spring_values(
            s,
            i,
            j,
            stiffness=stiffness,
            EA=EA,
            rest_length=rest_length,
            force_density=force_density,
            damping=damping,
            behavior=behavior,
            group=group,
        )
        rest = v.rest_length
        defaulted = bool(np.isnan(rest))
        if defaulted and all(0 <= e < self.n_particles for e in v.ends):
            a, b = v.ends
            with np.errstate(over="ignore", invalid="ignore"):  # the check says which
                rest = float(norms((self.positions[b] - self.positions[a])[None])[0])
        values = {"springs_ends": np.vstack([self.springs_ends, np.array([v.ends], np.int64)])}
        row = {
            "springs_stiffness": v.stiffness,
            "springs_EA": v.EA,
            "springs_force_density": v.force_density,
            "springs_rest_lengths": rest,
            "springs_damping": v.damping,
            "springs_behavior": v.behavior,
            "springs_groups": v.group,
        }
        for name, value in row.items():
            column = getattr(self, name)
            values[name] = np.append(column, np.array([value], column.dtype))
        before = getattr(self, "_rest_defaulted", np.zeros(s, bool))
        values["_rest_defaulted"] = np.append(before, defaulted)
        out = self._assigned(**values)
        check_springs(out, only=slice(s, s + 1))
        return out

    def subdivided(
        self,
        s: int,
        n: int = 2,
        *,
        mass: float = 0.0,
        points: Any = None,
    ) -> Model:
        """A copy in which spring ``s`` is ``n`` springs in series joined by ``n - 1`` particles.

        Each piece keeps the behaviour and group and gets 1/n of the rest length,
        n times the stiffness k (EA, where given, is kept: k = EA / rest length
        then is n times too; a force density q becomes n q, so each piece of
        length l / n still carries q l) and n times the damping: n springs, or n dashpots,
        in series act as one of 1/n of their coefficient, so the chain pulls and
        damps as spring ``s`` did. Spring ``s`` becomes the first piece, the others
        are appended in order from its first end to its second; the new particles
        are appended in the same order, free, unloaded, of ``mass`` each.

        Parameters
        ----------
        s : int
            The spring to split.
        n : int
            Number of pieces (>= 2).
        mass : float
            Mass of each new particle (default 0: the chain weighs what the spring did).
        points : (n - 1, 3) float, optional
            Where the new particles start (default: evenly along the spring
            between its ends' positions).

        >>> from funicular.examples import chain
        >>> m = chain(2).subdivided(0, 4)
        >>> m.n_particles, m.n_springs, m.springs_ends[[0, 2, 3, 4]].tolist()
        (6, 5, [[0, 3], [3, 4], [4, 5], [5, 1]])
        """
        self._check_spring(s)
        s = _index_value(s, "spring")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ModelError(f"spring {s}: subdivide into an integer n >= 2 pieces, got {n!r}")
        n = int(n)
        m_value = _number_value(mass, f"spring {s}: mass of the new particles")
        if m_value < 0:
            raise ModelError(f"spring {s}: the new particles' mass must be >= 0, got {mass!r}")
        a, b = (int(e) for e in self.springs_ends[s])
        if points is None:
            t = np.arange(1, n)[:, None] / n
            new = (1 - t) * self.positions[a] + t * self.positions[b]
        else:
            new = np.array(points, dtype=float)
            if new.shape != (n - 1, 3) or not np.isfinite(new).all():
                raise ModelError(
                    f"spring {s}: points must be {n - 1} rows of 3 finite numbers, "
                    f"got shape {new.shape}"
                )
        first = self.n_particles
        values = {
            "positions": np.vstack([self.positions, new]),
            "masses": np.append(self.masses, np.full(n - 1, m_value)),
            "fixed": np.vstack([self.fixed, np.zeros((n - 1, 3), bool)]),
            "loads": np.vstack([self.loads, np.zeros((n - 1, 3))]),
        }
        chain = [a, *range(first, first + n - 1), b]
        ends = np.array([chain[:-1], chain[1:]], np.int64).T
        k, ea, q = self.springs_stiffness[s], self.springs_EA[s], self.springs_force_density[s]
        pieces = {
            "springs_ends": ends,
            "springs_stiffness": np.full(n, k * n),  # NaN stays NaN where EA gives k
            "springs_EA": np.full(n, ea),
            "springs_force_density": np.full(n, q * n),  # n q · l/n: each carries q l
            "springs_rest_lengths": np.full(n, self.springs_rest_lengths[s] / n),
            "springs_damping": np.full(n, self.springs_damping[s] * n),
            "springs_behavior": np.full(n, self.springs_behavior[s], np.int8),
            "springs_groups": np.array([self.springs_groups[s]] * n, dtype=object),
        }
        for name, piece in pieces.items():
            column = getattr(self, name).copy()
            column[s] = piece[0]
            values[name] = np.concatenate([column, piece[1:]])
        defaulted = getattr(self, "_rest_defaulted", None)
        if defaulted is not None and len(defaulted) == self.n_springs:
            values["_rest_defaulted"] = np.concatenate([defaulted, np.full(n - 1, defaulted[s])])
        return self._assigned(**values)

    def _check_spring(self, s: Any) -> None:
        s = _index_value(s, "spring")
        if not 0 <= s < self.n_springs:
            raise ModelError(f"spring {s} does not exist (the model has {self.n_springs} springs)")
