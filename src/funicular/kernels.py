"""Which spring kernels the time integrators run: compiled (numba) or NumPy.

The per-step work of the integrators — the springs at new positions (vectors, lengths,
axial forces, energy, their sum on the particles), the implicit step's matrix-free
product and its incremental potential, the explicit schemes' moving-spring forces —
exists twice: as NumPy expressions over the spring arrays (:mod:`funicular.assembly`,
:mod:`funicular.solvers.dynamics`), and as loops compiled by numba
(:mod:`funicular._numba_kernels`, ``pip install numba`` or ``'funicular[fast]'``) that
make one pass over the springs where NumPy makes several, with no temporaries. Both give
the same numbers to round-off (the compiled loops sum in their own order); the NumPy
path is the fallback wherever numba is missing.

The choice: the environment variable ``FUNICULAR_KERNELS`` (``auto``, the default: numba
when it imports; ``numba``: numba or an error; ``numpy``: never numba), read once, or
:func:`use_kernels` at run time (tests compare both paths). numba is imported on the
first kernel call, never by ``import funicular``; its compiled code is cached on disk.
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = ["KERNELS", "active_kernels", "compiled", "use_kernels"]

KERNELS = ("auto", "numba", "numpy")
"""The settings :func:`use_kernels` and ``FUNICULAR_KERNELS`` accept."""

_ENVIRONMENT = "FUNICULAR_KERNELS"
_choice: str | None = None  # None: not decided yet (read the environment)
_module: ModuleType | None = None


def _check(choice: str, where: str) -> str:
    if choice not in KERNELS:
        raise ValueError(
            f"{where} must be one of {', '.join(repr(k) for k in KERNELS)}, got {choice!r}"
        )
    return choice


def use_kernels(choice: str | None) -> str:
    """Select the kernels (``"auto"``, ``"numba"``, ``"numpy"``; None: the environment's).

    Returns the kernels now active (``"numba"`` or ``"numpy"``).

    Raises
    ------
    ValueError
        ``choice`` is not one of :data:`KERNELS`.
    ImportError
        ``"numba"`` was asked for and numba does not import.
    """
    global _choice, _module
    if choice is None:
        choice = _check(os.environ.get(_ENVIRONMENT, "auto").strip().lower(), _ENVIRONMENT)
    _choice = _check(choice, "kernels")
    _module = None
    if _choice != "numpy":
        try:
            from . import _numba_kernels
        except ImportError as error:
            if _choice == "numba":
                raise ImportError(
                    "the numba kernels need numba: pip install numba, or 'funicular[fast]' "
                    f"({error})"
                ) from error
        else:
            _module = _numba_kernels
    return active_kernels()


def compiled() -> ModuleType | None:
    """The compiled kernels' module when they are selected and importable, else None."""
    if _choice is None:
        use_kernels(None)
    return _module


def active_kernels() -> str:
    """``"numba"`` when the compiled kernels run, ``"numpy"`` otherwise."""
    return "numba" if compiled() is not None else "numpy"
