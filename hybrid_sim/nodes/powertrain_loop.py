"""The former path of :mod:`hybrid_sim.sim.loop` (re-exported while parallel work moves over)."""

from hybrid_sim.sim.loop import *  # noqa: F403
from hybrid_sim.sim.loop import NS_PER_S, ZERO_COMMAND  # noqa: F401
