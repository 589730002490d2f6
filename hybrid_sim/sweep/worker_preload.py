"""Imported once by the embedded cluster's fork server, before it forks the workers
(``runner.WORKER_PRELOAD``): hybrid_sim, its compiled closed loop and the kernels loaded from numba's
cache by one short point. Each forked worker starts with them in memory, so that its first point
does not spend ~0.9 s importing the package and loading the cache (docs/sweep.md, "The cluster")."""

from hybrid_sim.sweep.point import run_point

WARM_UP_INPUTS = {"vehicle": "prius_gen4", "cycle": "accel_0_100", "dt": 0.01}
"""The point run at import: a 35 s scenario at 10 ms, the same code path as every sweep point."""

run_point(0, "warm-up", WARM_UP_INPUTS)  # never raises: a failure is its row's error, and the points report their own
