"""Domain errors of the model core. Messages name the offending parameter or value."""

from __future__ import annotations


class ModelError(Exception):
    """Base class of every error raised by :mod:`hybrid_sim.model`."""


class ParameterError(ModelError, ValueError):
    """A vehicle parameter set is invalid; the message names the parameter and its value."""


class CommandError(ModelError, ValueError):
    """A torque command cannot be applied (non-finite or of the wrong kind); the state is untouched."""
