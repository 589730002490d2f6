"""The ``dp`` strategy: follow an optimal trajectory (``hybrid_sim.optimal``) through the normal
controller path, the engine wanted ``CRANK_LEAD_S`` ahead of the trajectory's, the SOC held on its
SOC (docs/control.md, "Energy management").
"""

from __future__ import annotations

import numpy as np

from hybrid_sim.control.energy import EnergyParams, RuleStrategy
from hybrid_sim.control.limits import Limits
from hybrid_sim.control import kernel as ck

CRANK_LEAD_S = 0.5  # the engine start sequence takes about this long (cranking to firing speed)


class DpReplayStrategy(RuleStrategy):
    """Replays ``trajectory`` (a ``hybrid_sim.optimal.Trajectory`` or anything with the same columns).
    The arithmetic is :mod:`hybrid_sim.control.kernel`'s (``dp_*``); ``RK`` holds the trajectory."""

    def __init__(self, p, limits: Limits, params: EnergyParams, trajectory, *, mass_eq_kg: float, dt_s: float) -> None:
        super().__init__(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s)
        t = np.asarray(trajectory["t_s"], dtype=float)
        on = (np.asarray(trajectory["engine_on"], dtype=float) > 0.5).astype(float)
        w = np.asarray(trajectory["engine_speed_rad_s"], dtype=float)
        tq = np.asarray(trajectory["engine_torque_nm"], dtype=float)
        soc_ref = np.asarray(trajectory["soc"], dtype=float)
        values = [0.0] * ck.N_RK
        values[ck.T_N] = float(len(t))
        values[ck.T_LEAD] = CRANK_LEAD_S
        for column in (t, on, w, tq, soc_ref, np.diff(soc_ref) / np.diff(t)):
            values.extend(column.tolist())
        self.RK = ck.as_array(values)
