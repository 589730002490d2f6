"""Drive cycles (target speed traces) and synthetic scenarios, ROS-free (docs/control.md, "Cycles and
scenarios"; the shipped traces' provenance: ``hybrid_sim/cycles/data/README.md``)."""

from __future__ import annotations

from hybrid_sim.cycles.cycle import CYCLE_NAMES, SCENARIO_NAMES, Cycle, CycleError, load_cycle

__all__ = ["CYCLE_NAMES", "SCENARIO_NAMES", "Cycle", "CycleError", "load_cycle"]
