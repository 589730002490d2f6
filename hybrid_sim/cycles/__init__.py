"""Drive cycles (target speed traces) and synthetic scenarios. Pure Python, no rclpy.

>>> from hybrid_sim.cycles import load_cycle
>>> c = load_cycle("udds")
>>> round(c.distance_m)        # trapezoid integral of the trace, m
11990
>>> c.speed_at(240.0)          # m/s, linear interpolation
25.347168

Shipped cycles (``hybrid_sim/cycles/data``, provenance in its README.md): ``udds``, ``hwfet``,
``nedc``, ``wltc`` (= ``wltc_class3b``). Scenarios: ``accel_0_100``, ``cruise_120``, ``reverse``, ``wot``.
Any other name is read as a CSV path with columns ``time_s,speed_mps``.
"""

from __future__ import annotations

from hybrid_sim.cycles.cycle import CYCLE_NAMES, SCENARIO_NAMES, Cycle, CycleError, load_cycle

__all__ = ["CYCLE_NAMES", "SCENARIO_NAMES", "Cycle", "CycleError", "load_cycle"]
