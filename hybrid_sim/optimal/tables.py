"""Vectorised evaluation of the plant's component functions for the dynamic programme.

The components (``hybrid_sim.model.components``) are written for scalar floats. The DP needs them
on large arrays, so each function is evaluated once per solve on a grid of its own arguments and
interpolated from that table (bilinear in two arguments, linear in one). This is the one place that
turns the scalar component API into array functions; the tables are built from the component
methods themselves, never from copies of their constants.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import RegularGridInterpolator


def on_grid(fn, *axes: np.ndarray) -> np.ndarray:
    """``fn`` evaluated at every point of the grid spanned by ``axes`` (scalar calls, once)."""
    mesh = np.meshgrid(*axes, indexing="ij")
    flat = [m.ravel() for m in mesh]
    out = np.fromiter((fn(*map(float, args)) for args in zip(*flat)), dtype=float, count=flat[0].size)
    return out.reshape(mesh[0].shape)


class MachineTable:
    """Electric power P_e(ω, T) and the torque envelope of one machine, on arrays."""

    def __init__(self, machine, margin: float, n_speed: int = 241, n_torque: int = 241) -> None:
        self.max_speed = machine.max_speed_rad_s
        w = np.linspace(-machine.max_speed_rad_s, machine.max_speed_rad_s, n_speed)
        t = np.linspace(-machine.max_torque_nm, machine.max_torque_nm, n_torque)
        self._power = RegularGridInterpolator((w, t), on_grid(machine.electric_power_w, w, t), bounds_error=False, fill_value=None)
        wl = np.linspace(-machine.max_speed_rad_s, machine.max_speed_rad_s, 4001)
        lim = np.array([machine.torque_limits_nm(float(x)) for x in wl])
        self._w_lim, self._lo, self._hi = wl, lim[:, 0] * margin, lim[:, 1] * margin

    def electric_power_w(self, omega: np.ndarray, torque: np.ndarray) -> np.ndarray:
        omega, torque = np.broadcast_arrays(omega, torque)
        return self._power(np.stack([omega.ravel(), torque.ravel()], axis=-1)).reshape(omega.shape)

    def torque_limits_nm(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.interp(omega, self._w_lim, self._lo), np.interp(omega, self._w_lim, self._hi)


class BatteryTable:
    """Battery current I(SOC node, terminal power) for the SOC nodes of the DP grid."""

    def __init__(self, battery, soc_nodes: np.ndarray, p_min_w: float, p_max_w: float, n_power: int = 801) -> None:
        self.p = np.linspace(p_min_w, p_max_w, n_power)
        self.dp = self.p[1] - self.p[0]
        self.current = on_grid(battery.current_a, soc_nodes, self.p)  # (n_soc, n_power)

    def current_a(self, power_w: np.ndarray) -> np.ndarray:
        """Current at every SOC node for each power in ``power_w`` (shape (n_soc, len(power_w)))."""
        x = np.clip((np.asarray(power_w) - self.p[0]) / self.dp, 0.0, len(self.p) - 1.000001)
        k = x.astype(int)
        f = x - k
        return self.current[:, k] * (1.0 - f) + self.current[:, k + 1] * f
