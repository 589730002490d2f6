"""The strategy factory: the name of ``EnergyParams.strategy`` -> a strategy object (``rule``,
``ecms``, ``dp``; see ``hybrid_sim.control.energy``)."""

from __future__ import annotations

from hybrid_sim.control.ecms import EcmsStrategy
from hybrid_sim.control.energy import STRATEGY_NAMES, EnergyParams, RuleStrategy
from hybrid_sim.control.limits import Limits
from hybrid_sim.control.replay import DpReplayStrategy


def make_strategy(name: str, p, limits: Limits, params: EnergyParams, *, mass_eq_kg: float, dt_s: float, trajectory=None,
                  start_energy_j: float = 0.0, min_run_s: float = 2.0, cycle=None, supervisor=None) -> RuleStrategy:
    """The strategy called ``name`` for parameter set ``p`` (``trajectory``: for ``dp``; ``start_energy_j``
    and ``min_run_s``: for ``ecms``; ``cycle``: for ``rule`` and ``ecms``; ``supervisor``
    (SupervisorParams): for ``rule``; see ``RuleStrategy`` and ``EcmsStrategy``)."""
    if name == "rule":
        return RuleStrategy(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s, cycle=cycle, supervisor=supervisor)
    if name == "ecms":
        return EcmsStrategy(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s, start_energy_j=start_energy_j,
                            min_run_s=min_run_s, cycle=cycle)
    if name == "dp":
        if trajectory is None:
            raise ValueError("strategy 'dp' needs an optimal trajectory (hybrid-sim optimal --out FILE)")
        return DpReplayStrategy(p, limits, params, trajectory, mass_eq_kg=mass_eq_kg, dt_s=dt_s)
    raise ValueError(f"unknown strategy {name!r} (known: {', '.join(STRATEGY_NAMES)})")
