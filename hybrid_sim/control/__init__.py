"""The supervisory controller (pure Python, no rclpy): regimes, supervisor, driver, energy
management, torque allocation. See docs/control.md.

>>> from hybrid_sim.control import Controller, ControllerSettings, Regime, observation_from_messages
"""

from __future__ import annotations

from hybrid_sim.control.allocation import AllocationParams, Allocator
from hybrid_sim.control.controller import ControlError, Controller, ControllerOutput, ControllerSettings
from hybrid_sim.control.driver import DriverParams, driver_arrays
from hybrid_sim.control.energy import STRATEGY_NAMES, EnergyParams, RuleStrategy
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.control.observation import Observation, observation_from_fields, observation_from_messages
from hybrid_sim.control.regimes import Regime
from hybrid_sim.control.supervisor import SupervisorParams

__all__ = [
    "AllocationParams", "Allocator", "ControlError", "Controller", "ControllerOutput", "ControllerSettings",
    "DriverParams", "driver_arrays", "EnergyParams", "LimitParams", "Limits", "RuleStrategy", "STRATEGY_NAMES",
    "Observation", "Regime", "SupervisorParams", "observation_from_fields", "observation_from_messages",
]
