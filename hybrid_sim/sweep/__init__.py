"""Parameter sweeps: a spec expanded into points, one headless run per point on Dask, one table row
per point and a plot; ROS-free (docs/sweep.md)."""

from hybrid_sim.sweep.runner import run_sweep
from hybrid_sim.sweep.spec import load_spec, parse_spec

__all__ = ["load_spec", "parse_spec", "run_sweep"]
