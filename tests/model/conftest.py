import warnings

import pytest

from hybrid_sim.model import ParameterWarning, load_params


def _load(name="prius_gen2", overrides=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterWarning)
        return load_params(name, overrides)


@pytest.fixture(scope="session")
def gen2():
    return _load("prius_gen2")


@pytest.fixture(scope="session")
def gen4():
    return _load("prius_gen4")


@pytest.fixture
def make_params():
    """make_params(name="prius_gen2", **{"section.key": value}) -> validated Params."""

    def make(name="prius_gen2", overrides=None, **kw):
        return _load(name, {**(overrides or {}), **kw})

    return make
