"""The operating regimes of the power-split hybrid (paper, "The functioning ways of the hybrid
system"; docs/control.md, "Regimes"): the engine start has its own member, for its own allocation.
"""

from __future__ import annotations

from enum import Enum


class Regime(Enum):
    """Operating regime; ``value`` is the text published on ``/controller/regime``."""

    EV_LAUNCH = "EV_LAUNCH"            # MG2 from the battery, engine stopped and held, MG1 free
    ENGINE_START = "ENGINE_START"      # MG1 cranks the engine to firing speed, MG2 compensates; then fuel
    POWER_SPLIT = "POWER_SPLIT"        # engine + MG2 propel, MG1 generates and sets the engine speed
    MG1_LOCKED = "MG1_LOCKED"          # sun locked: omega1 (1+i) = i omega4, engine + MG2 propel
    MAX_POWER = "MAX_POWER"            # engine at full power, MG2 and the battery at their limits
    REGEN_BRAKING = "REGEN_BRAKING"    # MG2 generates, engine stopped, MG1 free, friction blends in
    REVERSE = "REVERSE"                # MG2 turns backwards, engine stopped, MG1 free


REGIME_CODE: dict[Regime, int] = {r: k for k, r in enumerate(Regime)}
"""Each regime's integer code in :mod:`hybrid_sim.control.kernel` (``R_*``: the order of the members)."""
REGIMES: tuple[Regime, ...] = tuple(Regime)
