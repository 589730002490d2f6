"""The operating regimes of the power-split hybrid (paper, "The functioning ways of the hybrid system").

The paper describes seven ways of running; the product brief counts six regimes, engine start being
the transition between EV launch and the engine-on regimes. It is kept as its own member here because
it has its own torque allocation (MG1 cranks the engine, MG2 compensates the reaction, then fuel).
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

    @property
    def engine_fuelled(self) -> bool:
        """True for the regimes in which the engine burns fuel."""
        return self in ENGINE_ON

    @classmethod
    def parse(cls, text: str) -> Regime:
        try:
            return cls[text.strip().upper()]
        except KeyError:
            raise ValueError(f"unknown regime {text!r} (known: {', '.join(r.value for r in cls)})") from None


ENGINE_ON: frozenset[Regime] = frozenset({Regime.POWER_SPLIT, Regime.MG1_LOCKED, Regime.MAX_POWER})
ENGINE_OFF: frozenset[Regime] = frozenset({Regime.EV_LAUNCH, Regime.REGEN_BRAKING, Regime.REVERSE})

REGIME_CODE: dict[Regime, int] = {r: k for k, r in enumerate(Regime)}
"""Each regime's integer code in :mod:`hybrid_sim.control.kernel` (``R_*``: the order of the members)."""
REGIMES: tuple[Regime, ...] = tuple(Regime)
