"""Parameter sweeps: a spec (grid or list over vehicles, cycles, strategies, initial SOC, the
physics step and vehicle parameters by dotted key) expanded into points, one headless run per point
on Dask distributed, one table row per point (Parquet and CSV) and a plot. ROS-free.

>>> from hybrid_sim.sweep import load_spec, run_sweep      # doctest: +SKIP
>>> outcome = run_sweep(load_spec("examples/sweep.yaml"), "/tmp/sweep")   # doctest: +SKIP
"""

from hybrid_sim.sweep.runner import run_sweep
from hybrid_sim.sweep.spec import load_spec, parse_spec

__all__ = ["load_spec", "parse_spec", "run_sweep"]
