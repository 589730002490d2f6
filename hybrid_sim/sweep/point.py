"""One sweep point, what a Dask worker runs: a headless run from a point's inputs as one table row;
any error of the point is the row's ``error`` (``status`` "error"), never raised.
"""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path
from typing import Any

STATUS_OK = "ok"
STATUS_ERROR = "error"

ROW_KEYS = ("point_id", "index", "status", "error")
"""The columns every row starts with, before the inputs and the figures."""

TIMING_KEYS = ("wall_s", "cpu_s", "started_unix_s", "worker")
"""Columns that depend on the machine and its load, not on the inputs (the rest of a row does not):
the point's wall time and the CPU time of its worker process while it ran, s; when it started (Unix
time, s) and where (``host:pid`` of the worker process), which give a sweep's timeline."""


def figures(summary: dict[str, Any]) -> dict[str, Any]:
    """The figures of a run summary as flat columns: scalars under their own names, each entry of
    a dict figure as ``name.key`` (``regime_time_s.power_split``, ``ledger_j.fuel_chemical_j``).
    The names are those of ``hybrid-sim run --json``/``analyze --json``; vehicle and cycle are
    inputs, and the wall time is kept apart (TIMING_KEYS)."""
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if key in ("vehicle", "cycle", "wall_s", "dt_s"):
            continue
        if isinstance(value, dict):
            for sub, v in sorted(value.items()):
                out[f"{key}.{sub}"] = v
        else:
            out[key] = value
    return out


def error_text(exc: BaseException) -> str:
    """One line: the exception's class and the first line of its message."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def run_point(index: int, point_id: str, inputs: dict[str, Any], bag_dir: str | None = None) -> dict[str, Any]:
    """Run one point (``inputs`` as :class:`hybrid_sim.sweep.spec.Point` holds them) and return its
    row: ROW_KEYS, the inputs, the figures (ok) or the error (error), and TIMING_KEYS. With
    ``bag_dir`` the run is recorded there as a bag folder named by the point id."""
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams
    from hybrid_sim.sim.headless import run_headless
    from hybrid_sim.model import load_params
    from hybrid_sim.model.params import parameter_warnings_ignored
    from hybrid_sim.sweep.spec import parameter_overrides

    row: dict[str, Any] = {"point_id": point_id, "index": index, "status": STATUS_OK, "error": None}
    row.update(inputs)
    started, t0, cpu0 = time.time(), time.perf_counter(), time.process_time()
    writer = None
    try:
        overrides = parameter_overrides(inputs)
        with parameter_warnings_ignored():  # the point's row says what it ran
            params = load_params(inputs["vehicle"], overrides=overrides or None)
        strategy = inputs.get("strategy")  # validated by the controller; None: the default settings
        settings = None if strategy is None else ControllerSettings(energy=EnergyParams(strategy=strategy))
        if bag_dir is not None:
            from hybrid_sim.sim.headless import BagSink

            writer = BagSink(Path(bag_dir) / point_id, params, settings)
        result = run_headless(params, inputs["cycle"], settings=settings, soc0=inputs.get("soc0"), dt_s=inputs["dt"],
                              sink=writer)
        row.update(figures(result.summary))
    except Exception as exc:  # noqa: BLE001 - every failure of a point is that point's row
        row["status"], row["error"] = STATUS_ERROR, error_text(exc)
    finally:
        if writer is not None:
            try:
                writer.close()
            except Exception as exc:  # noqa: BLE001
                row["status"], row["error"] = STATUS_ERROR, error_text(exc)
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.process_time() - cpu0
    row["started_unix_s"] = started
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row
