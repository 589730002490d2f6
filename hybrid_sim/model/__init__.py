"""Model core: the paper's power-split dynamics (corrected), locks, components and the energy ledger.

Pure Python + numpy; imports without rclpy.

>>> from hybrid_sim.model import load_params, Powertrain, Command
>>> pt = Powertrain(load_params("prius_gen2"), dt_s=1e-3)
>>> s = pt.reset(speed_mps=0.0, soc=0.6)
>>> s = pt.step(Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=150.0))
"""

from .components import GearSet
from .errors import CommandError, ModelError, ParameterError
from .params import ParameterWarning, acceleration_test_params, load_params, params_from_mapping
from .powertrain import LEDGER_KEYS, Command, Powertrain, State, ledger_residual_rel

__all__ = [
    "Command",
    "CommandError",
    "GearSet",
    "LEDGER_KEYS",
    "ModelError",
    "ParameterError",
    "ParameterWarning",
    "Powertrain",
    "State",
    "acceleration_test_params",
    "ledger_residual_rel",
    "load_params",
    "params_from_mapping",
]
