"""Second-order forward differentiation over a fixed set of variables, vectorised over elements.

A :class:`Jet` holds, for each of m elements, a value, its gradient by k variables and
(optionally) its Hessian. Arithmetic on jets applies the chain rule exactly, so the
derivatives are those of the formula evaluated, exact to round-off (no step size, no
truncation): what the rod and joint elements use for their forces and Hessian blocks.

>>> import numpy as np
>>> x = variables(np.array([[[3.0, 4.0, 0.0]]]))  # one element, one point: 3 variables
>>> r = sqrt(x[0][0] * x[0][0] + x[0][1] * x[0][1])
>>> float(r.v[0]), np.round(r.g[0], 12).tolist()
(5.0, [0.6, 0.8, 0.0])
>>> np.round(r.h[0], 3).tolist()[0]
[0.128, -0.096, 0.0]
"""

from __future__ import annotations

import numpy as np

__all__ = ["Jet", "atan2", "cross", "dot", "sqrt", "variables"]


class Jet:
    """Values (m,), gradients (m, k) and Hessians (m, k, k) or None (first order only)."""

    __slots__ = ("g", "h", "v")

    def __init__(self, v: np.ndarray, g: np.ndarray, h: np.ndarray | None) -> None:
        self.v, self.g, self.h = v, g, h

    def __add__(self, other: Jet | np.ndarray | float) -> Jet:
        if isinstance(other, Jet):
            h = None if self.h is None else self.h + other.h
            return Jet(self.v + other.v, self.g + other.g, h)
        return Jet(self.v + other, self.g, self.h)

    __radd__ = __add__

    def __neg__(self) -> Jet:
        return Jet(-self.v, -self.g, None if self.h is None else -self.h)

    def __sub__(self, other: Jet | np.ndarray | float) -> Jet:
        return self + (-other)

    def __rsub__(self, other: np.ndarray | float) -> Jet:
        return (-self) + other

    def __mul__(self, other: Jet | np.ndarray | float) -> Jet:
        if isinstance(other, Jet):
            a, b = self, other
            g = a.v[:, None] * b.g + b.v[:, None] * a.g
            h = None
            if a.h is not None:
                cross_term = a.g[:, :, None] * b.g[:, None, :]
                h = (
                    a.v[:, None, None] * b.h
                    + b.v[:, None, None] * a.h
                    + cross_term
                    + cross_term.transpose(0, 2, 1)
                )
            return Jet(a.v * b.v, g, h)
        c = np.asarray(other, float)
        h = None if self.h is None else (c[..., None, None] if c.ndim else c) * self.h
        return Jet(self.v * c, (c[..., None] if c.ndim else c) * self.g, h)

    __rmul__ = __mul__

    def __truediv__(self, other: Jet | np.ndarray | float) -> Jet:
        if isinstance(other, Jet):
            return self * _unary(other, 1.0 / other.v, -1.0 / other.v**2, 2.0 / other.v**3)
        return self * (1.0 / np.asarray(other, float))

    def __rtruediv__(self, other: np.ndarray | float) -> Jet:
        inv = _unary(self, 1.0 / self.v, -1.0 / self.v**2, 2.0 / self.v**3)
        return inv * other


def _unary(a: Jet, f: np.ndarray, d1: np.ndarray, d2: np.ndarray) -> Jet:
    """f(a) from f, f' and f'' at a's value."""
    g = d1[:, None] * a.g
    h = None
    if a.h is not None:
        h = d1[:, None, None] * a.h + d2[:, None, None] * a.g[:, :, None] * a.g[:, None, :]
    return Jet(f, g, h)


def sqrt(a: Jet | np.ndarray) -> Jet | np.ndarray:
    """√a of a jet or an array."""
    if not isinstance(a, Jet):
        return np.sqrt(a)
    r = np.sqrt(a.v)
    return _unary(a, r, 0.5 / r, -0.25 / (r * a.v))


def atan2(y: Jet | np.ndarray, x: Jet | np.ndarray) -> Jet | np.ndarray:
    """The angle atan2(y, x) of jets (or arrays), with its exact derivatives."""
    if not isinstance(y, Jet) and not isinstance(x, Jet):
        return np.arctan2(y, x)
    k = y.g.shape[1] if isinstance(y, Jet) else x.g.shape[1]
    m = len(y.v) if isinstance(y, Jet) else len(x.v)
    second = (y.h if isinstance(y, Jet) else x.h) is not None
    zero = Jet(np.zeros(m), np.zeros((m, k)), np.zeros((m, k, k)) if second else None)
    y = y if isinstance(y, Jet) else zero + y
    x = x if isinstance(x, Jet) else zero + x
    r2 = x.v**2 + y.v**2
    fy, fx = x.v / r2, -y.v / r2
    g = fy[:, None] * y.g + fx[:, None] * x.g
    h = None
    if y.h is not None:
        fyy, fxx, fxy = -2 * x.v * y.v / r2**2, 2 * x.v * y.v / r2**2, (y.v**2 - x.v**2) / r2**2
        gy, gx = y.g, x.g
        yx = gy[:, :, None] * gx[:, None, :]
        h = (
            fy[:, None, None] * y.h
            + fx[:, None, None] * x.h
            + fyy[:, None, None] * gy[:, :, None] * gy[:, None, :]
            + fxx[:, None, None] * gx[:, :, None] * gx[:, None, :]
            + fxy[:, None, None] * (yx + yx.transpose(0, 2, 1))
        )
    return Jet(np.arctan2(y.v, x.v), g, h)


Vector = tuple  # three components, each a Jet or an (m,) array


def dot(a: Vector, b: Vector):
    """a · b of two 3-vectors given by components."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vector, b: Vector) -> Vector:
    """a × b of two 3-vectors given by components."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def variables(points: np.ndarray, order: int = 2) -> list[Vector]:
    """The coordinates of ``points`` (m, s, 3) as jets over their 3·s variables (ordered
    point by point); ``order=0`` gives plain arrays, 1 gradients only."""
    m, s, _ = points.shape
    if order == 0:
        return [tuple(points[:, p, c] for c in range(3)) for p in range(s)]
    k = 3 * s
    out = []
    for p in range(s):
        components = []
        for c in range(3):
            g = np.zeros((m, k))
            g[:, 3 * p + c] = 1.0
            h = np.zeros((m, k, k)) if order == 2 else None
            components.append(Jet(points[:, p, c].astype(float), g, h))
        out.append(tuple(components))
    return out
