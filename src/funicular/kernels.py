"""Which spring kernels the time integrators run: compiled (numba) or NumPy.

The per-step work of the integrators — the springs at new positions (vectors, lengths,
axial forces, energy, their sum on the particles), the implicit step's matrix-free
product and its incremental potential, the explicit schemes' moving-spring forces —
exists twice: as NumPy expressions over the spring arrays (:mod:`funicular.assembly`,
:mod:`funicular.solvers.dynamics`), and as loops compiled by numba
(:mod:`funicular._numba_kernels`, ``pip install numba`` or ``'funicular[fast]'``) that
make one pass over the springs where NumPy makes several, with no temporaries. Both give
the same numbers to round-off (the compiled loops sum in their own order); the NumPy
path is the fallback wherever numba is missing. The stiffness matrix's block scatter
(:class:`funicular.structure.BlockScatter`, used by every solver) has a compiled pass
too, equal to its NumPy path to the last bit (:func:`compiled_if_worth`).

The choice: the environment variable ``FUNICULAR_KERNELS`` (``auto``, the default: numba
when it imports, for nets of at least :data:`AUTO_MIN_SPRINGS` springs; ``numba``: numba
for every net, or an error; ``numpy``: never numba), read once, or :func:`use_kernels`
at run time (tests compare both paths). numba is imported on the first compiled call,
never by ``import funicular``; its compiled code is cached on disk.
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = [
    "AUTO_MIN_SPRINGS",
    "KERNELS",
    "active_kernels",
    "compiled",
    "compiled_if_worth",
    "use_kernels",
]

KERNELS = ("auto", "numba", "numpy")
"""The settings :func:`use_kernels` and ``FUNICULAR_KERNELS`` accept."""

AUTO_MIN_SPRINGS = 5000
"""Under ``auto``, a net with fewer springs runs the NumPy kernels: its steps' NumPy work
is small, and importing numba (a fraction of a second, once per process) would cost a
short run more than the compiled loops save."""

_ENVIRONMENT = "FUNICULAR_KERNELS"
_choice: str | None = None  # None: not decided yet (read the environment)
_module: ModuleType | None = None
_tried = False  # whether numba's import was attempted under the current choice


def _check(choice: str, where: str) -> str:
    if choice not in KERNELS:
        raise ValueError(
            f"{where} must be one of {', '.join(repr(k) for k in KERNELS)}, got {choice!r}"
        )
    return choice


def use_kernels(choice: str | None) -> str:
    """Select the kernels (``"auto"``, ``"numba"``, ``"numpy"``; None: the environment's).

    Returns the kernels a large net now runs (``"numba"`` or ``"numpy"``).

    Raises
    ------
    ValueError
        ``choice`` is not one of :data:`KERNELS`.
    ImportError
        ``"numba"`` was asked for and numba does not import.
    """
    _select(choice)
    return active_kernels()


def _select(choice: str | None) -> None:
    """Set the choice (None: the environment's); import numba at once only for ``numba``."""
    global _choice, _module, _tried
    if choice is None:
        choice = _check(os.environ.get(_ENVIRONMENT, "auto").strip().lower(), _ENVIRONMENT)
    _choice = _check(choice, "kernels")
    _module, _tried = None, False
    if _choice == "numba":
        _load()


def _load() -> ModuleType | None:
    """The compiled kernels' module, imported on the first call (None: numba is missing)."""
    global _module, _tried
    if not _tried:
        _tried = True
        try:
            from . import _numba_kernels
        except ImportError as error:
            if _choice == "numba":
                _tried = False
                raise ImportError(
                    "the numba kernels need numba: pip install numba, or 'funicular[fast]' "
                    f"({error})"
                ) from error
        else:
            _module = _numba_kernels
    return _module


def compiled(springs: int | None = None) -> ModuleType | None:
    """The compiled kernels' module for a net of ``springs`` springs (None: a large one),
    or None where the NumPy kernels run (chosen, numba missing, or ``auto`` on a net below
    :data:`AUTO_MIN_SPRINGS`)."""
    if _choice is None:
        _select(None)
    if _choice == "numpy" or (
        _choice == "auto" and springs is not None and springs < AUTO_MIN_SPRINGS
    ):
        return None
    return _load()


def compiled_if_worth(springs: int, worth_from: int) -> ModuleType | None:
    """The compiled kernels for a few passes over ``springs`` springs, or None for NumPy's.

    As :func:`compiled`, except that under ``auto`` numba is imported for this only on
    nets of at least ``worth_from`` springs: a job of a few dozen passes (a static solve's
    assemblies) saves less than numba's import and first call cost on a smaller net. Where
    numba is imported already (by a time integrator), its kernels run from
    :data:`AUTO_MIN_SPRINGS` springs, as there.
    """
    if _choice is None:
        _select(None)
    if _choice == "auto" and springs < worth_from and _module is None:
        return None
    return compiled(springs)


def active_kernels(springs: int | None = None) -> str:
    """``"numba"`` when a net of ``springs`` springs (None: a large one) runs the compiled
    kernels, ``"numpy"`` otherwise."""
    return "numba" if compiled(springs) is not None else "numpy"
