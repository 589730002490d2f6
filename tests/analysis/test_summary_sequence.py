"""The regime and speed-error figures of a run's summary (analysis.summary, vectorised) against a
plain reference: hand-built sequences with known answers, random ones against the sample-by-sample
definition, and whole runs."""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_sim.analysis.summary import able_mask, summarize
from hybrid_sim.control.regimes import REGIME_CODE, Regime
from hybrid_sim.model import load_params

EV, START, SPLIT, REGEN = (Regime.EV_LAUNCH.value, Regime.ENGINE_START.value, Regime.POWER_SPLIT.value,
                           Regime.REGEN_BRAKING.value)


def reference(regimes: list[str], saturated: np.ndarray, dt_s: float) -> dict:
    """The figures by their definitions, sample by sample."""
    able = ~saturated
    k = int(round(3.0 / dt_s))
    for idx in np.flatnonzero(saturated):
        able[idx: idx + k] = False
    stays: list[tuple[str, float]] = []  # (regime, duration as a running total of dt_s)
    for rg in regimes:
        if stays and stays[-1][0] == rg:
            stays[-1] = (rg, stays[-1][1] + dt_s)
        else:
            stays.append((rg, dt_s))
    pairs = list(zip(regimes, regimes[1:]))
    return {
        "able": able,
        "transitions": sum(1 for a, b in pairs if a != b),
        "engine_starts": sum(1 for a, b in pairs if b == START and a != b),
        "short_stays": sum(1 for rg, d in stays[1:-1] if d < 1.0 and rg != START),
    }


def series_of(regimes: list[str], saturated: np.ndarray, dt_s: float, seed: int = 0) -> dict[str, np.ndarray]:
    n = len(regimes)
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt_s
    speed = np.abs(rng.normal(10.0, 3.0, n))
    return {"t_s": t, "speed_mps": speed, "target_mps": speed + rng.normal(0.0, 0.2, n), "soc": np.full(n, 0.6),
            "fuel_g": np.linspace(0.0, 10.0, n), "distance_m": np.cumsum(speed) * dt_s,
            "omega_engine": np.zeros(n), "omega_mg1": np.zeros(n), "omega_mg2": np.zeros(n),
            "saturated": saturated.astype(float)}


def figures(regimes, saturated, dt_s):
    p = load_params("prius_gen4")
    cycle = type("C", (), {"name": "hand-built"})()
    codes = np.array([REGIME_CODE[Regime(rg)] for rg in regimes], dtype=np.int64)
    s = summarize(p, cycle, series_of(regimes, saturated, dt_s), codes, dt_s)
    err = series_of(regimes, saturated, dt_s)["target_mps"] - series_of(regimes, saturated, dt_s)["speed_mps"]
    return s, err


def test_a_hand_built_sequence():
    dt = 0.1
    # EV 0.5 s (cut by the start), SPLIT 0.3 s (short), ENGINE_START 0.2 s (excepted), SPLIT 2 s,
    # REGEN exactly 10 samples (0.1 added 10 times is 0.9999999999999999 s: short), EV 0.4 s (cut by the end)
    regimes = [EV] * 5 + [SPLIT] * 3 + [START] * 2 + [SPLIT] * 20 + [REGEN] * 10 + [EV] * 4
    sat = np.zeros(len(regimes), dtype=bool)
    sat[[6, 20]] = True  # 3 s = 30 samples from each on
    s, err = figures(regimes, sat, dt)
    assert s["transitions"] == 5
    assert s["engine_starts"] == 1
    assert s["short_stays"] == 2
    able = np.ones(len(regimes), dtype=bool)
    able[6:] = False  # 6..35 and 20..49 cover the rest of the run's 44 samples
    assert s["speed_error_max_able_mps"] == float(np.max(np.abs(err[able])))
    assert s["limited_time_s"] == pytest.approx(0.2)
    assert s["regime_count"] == {EV: 2, SPLIT: 2, START: 1, REGEN: 1}


def test_able_mask_by_its_definition():
    sat = np.zeros(12, dtype=bool)
    sat[[2, 3, 9]] = True
    assert able_mask(sat, 3).tolist() == [True, True] + [False] * 4 + [True] * 3 + [False] * 3
    assert able_mask(sat, 0).tolist() == (~sat).tolist()  # a window under one sample: the saturated ones only
    assert able_mask(np.zeros(0, dtype=bool), 3).tolist() == []


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("dt", [0.01, 0.1, 0.05])
def test_random_sequences_match_the_sample_by_sample_definition(seed, dt):
    rng = np.random.default_rng(seed)
    names = [rg.value for rg in Regime]
    regimes: list[str] = []
    while len(regimes) < 3000:  # stays of 1-150 samples, some the same regime again (no change)
        regimes += [names[rng.integers(len(names))]] * int(rng.integers(1, 150))
    sat = rng.random(len(regimes)) < 0.002
    s, err = figures(regimes, sat, dt)
    ref = reference(regimes, sat, dt)
    for key in ("transitions", "engine_starts", "short_stays"):
        assert s[key] == ref[key], key
    assert s["speed_error_max_able_mps"] == (float(np.max(np.abs(err[ref["able"]]))) if ref["able"].any() else 0.0)


@pytest.mark.parametrize("cycle", ["udds", "hwfet", "nedc"])
def test_whole_runs_match_the_sample_by_sample_definition(cycle):
    from hybrid_sim.sim.headless import run_headless

    r = run_headless("prius_gen4", cycle, dt_s=0.01)
    sat = r.series["saturated"] > 0.5
    ref = reference(r.regimes, sat, 0.01)
    assert r.summary["transitions"] > 10
    for key in ("transitions", "engine_starts", "short_stays"):
        assert r.summary[key] == ref[key], key
    err = r.series["target_mps"] - r.series["speed_mps"]
    assert r.summary["speed_error_max_able_mps"] == float(np.max(np.abs(err[ref["able"]])))
