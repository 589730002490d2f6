import pytest

from hybrid_sim.model import load_params
from hybrid_sim.model.params import parameter_warnings_ignored


def _load(name="prius_gen2", overrides=None):
    with parameter_warnings_ignored():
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
