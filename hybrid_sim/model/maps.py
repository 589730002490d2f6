"""Two-dimensional maps (engine fuel rate, machine losses) packed for the kernel, whose
:func:`kernel.map2` evaluates them (docs/model.md, "Components"): a bicubic Hermite patch per cell
(C¹) with monotone PCHIP (Fritsch–Carlson) node slopes along each grid line and the cross slope
∂²z/∂x∂y the centred difference of ∂z/∂y along x; the argument held at the grid's edges.

Packed layout (floats): [nx, ny, x[nx], y[ny], z[nx·ny], z_x, z_y, z_xy] (row-major, x outer).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import kernel


def pchip_slopes(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Node slopes dz/dx of the monotone piecewise-cubic interpolant of z(x) along axis 0."""
    hk = np.diff(x).reshape((-1,) + (1,) * (z.ndim - 1))
    delta = np.diff(z, axis=0) / hk
    d = np.zeros_like(z, dtype=float)
    w1 = 2.0 * hk[1:] + hk[:-1]
    w2 = hk[1:] + 2.0 * hk[:-1]
    same = (delta[:-1] * delta[1:]) > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same, inner, 0.0)
    d[0], d[-1] = delta[0], delta[-1]  # secant slopes at the ends
    return d


def pack(xs: ArrayLike, ys: ArrayLike, z: ArrayLike) -> np.ndarray:
    """The packed map (see the module docstring) of z[i][j] = z(xs[i], ys[j])."""
    x = np.asarray(xs, dtype=float)
    y = np.asarray(ys, dtype=float)
    zz = np.asarray(z, dtype=float)
    if zz.shape != (x.size, y.size):
        raise ValueError(f"map values have shape {zz.shape}, the grid is {x.size} x {y.size}")
    zx = pchip_slopes(x, zz)
    zy = pchip_slopes(y, zz.T).T
    zxy = np.gradient(zy, x, axis=0)  # x.size >= 2: pchip_slopes needs two nodes
    return np.concatenate(([float(x.size), float(y.size)], x, y, zz.ravel(), zx.ravel(), zy.ravel(), zxy.ravel()))


def as_kernel_array(packed: np.ndarray):
    """The packed map as the kernel wants it: a numpy array when compiled, a list otherwise."""
    return packed if kernel.jit_enabled() else packed.tolist()

