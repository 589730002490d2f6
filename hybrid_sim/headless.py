"""The former path of :mod:`hybrid_sim.sim.headless` (re-exported while parallel work moves over)."""

from hybrid_sim.sim.headless import *  # noqa: F403
from hybrid_sim.sim.headless import soc_correction_of, summarize  # noqa: F401
