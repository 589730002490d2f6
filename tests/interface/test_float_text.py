"""hybrid_sim.interface.float_text.float_texts: the text of each float is Python's ``repr`` of it."""

from __future__ import annotations

import numpy as np

from hybrid_sim.interface.float_text import float_texts


def _cases() -> np.ndarray:
    """Random bit patterns (every exponent, subnormals, NaNs of any sign and payload), values with
    few digits (integers, decimals, their powers of ten), every power of two, the powers of ten and
    their neighbours, and the edges of repr's positional range."""
    rng = np.random.default_rng(2026)
    n = 4000
    powers_of_ten = np.array([float(f"1e{e}") for e in range(-323, 309)])
    edges = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
                      1e16, 1e15, 9999999999999998.0, 1e-4, 1e-5, 0.1, 0.3, 2.0**53, 123456789012345678.0])
    return np.concatenate([
        np.frombuffer(rng.bytes(8 * n), dtype=np.float64),
        rng.normal(size=n) * 10.0 ** rng.integers(-30, 30, n),
        rng.integers(-2**62, 2**62, n).astype(float),
        np.round(rng.normal(size=n) * 1e6) / 10.0 ** rng.integers(0, 7, n),
        rng.integers(-100000, 100000, n).astype(float) * 10.0 ** rng.integers(-20, 20, n),
        np.frombuffer(rng.integers(0, 2**52, n, dtype=np.int64).tobytes(), dtype=np.float64),  # subnormal
        np.ldexp(1.0, np.arange(-1074, 1024)),
        powers_of_ten, np.nextafter(powers_of_ten, np.inf), np.nextafter(powers_of_ten, -np.inf),
        edges, -edges,
    ])


def test_float_texts_are_repr() -> None:
    values = _cases()
    assert float_texts(values) == [repr(v) for v in values.tolist()]


def test_float_texts_of_any_shape_and_of_none() -> None:
    assert float_texts([[1.5, -2.0], [3e300, 0.0]]) == ["1.5", "-2.0", "3e+300", "0.0"]
    assert float_texts(np.zeros((3, 0))) == [] and float_texts([]) == []
