"""Model core: the paper's power-split dynamics (corrected), locks, components and the energy ledger.

Pure Python + numpy; imports without rclpy.

>>> from hybrid_sim.model import load_params, Powertrain, Command
>>> pt = Powertrain(load_params("prius_gen2"), dt_s=1e-3)
>>> s = pt.reset(speed_mps=0.0, soc=0.6)
>>> s = pt.step(Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=150.0))
"""

from .components import Battery, ElectricMachine, Engine, GearSet, Vehicle
from .errors import CommandError, ModelError, ParameterError
from .params import (
    DEFAULT_VEHICLE,
    SHIPPED_VEHICLES,
    Locks,
    MassMatrix,
    ParameterWarning,
    Params,
    acceleration_test_params,
    apply_overrides,
    load_params,
    params_from_mapping,
    params_to_mapping,
)
from .powertrain import LEDGER_KEYS, Command, Powertrain, State, ledger_residual_rel

__all__ = [
    "Battery",
    "Command",
    "CommandError",
    "DEFAULT_VEHICLE",
    "ElectricMachine",
    "Engine",
    "GearSet",
    "LEDGER_KEYS",
    "Locks",
    "MassMatrix",
    "ModelError",
    "ParameterError",
    "ParameterWarning",
    "acceleration_test_params",
    "apply_overrides",
    "Params",
    "Powertrain",
    "SHIPPED_VEHICLES",
    "State",
    "Vehicle",
    "ledger_residual_rel",
    "load_params",
    "params_from_mapping",
    "params_to_mapping",
]
