#!/usr/bin/env python3
"""Micro-experiment: how long a Python process takes to exit after its last statement, by what it
imported: each case is a child process that writes a timestamp as its last statement; its exit is
the time from that stamp to the child's end (its standard error goes to a file, so the wait ends
with the process).

    python benchmarks/experiments/exit_cost.py [REPEATS]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {
    "nothing": "pass",
    "numpy": "import numpy",
    "numba": "import numba",
    "a headless run's modules": "import hybrid_sim.sim.headless",
    "a sweep point run (kernels loaded)": ("from hybrid_sim.sweep.point import run_point; "
                                           "run_point(0, 'x', {'vehicle': 'prius_gen4', 'cycle': 'accel_0_100', 'dt': 0.01})"),
    "pyarrow": "import pyarrow.parquet, pyarrow.csv",
    "matplotlib": "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot",
    "distributed": "import distributed",
    "a sweep's modules": ("import distributed, hybrid_sim.sweep.runner, hybrid_sim.sim.headless, pyarrow.parquet, "
                          "matplotlib.pyplot"),
}


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    stamp_file = Path(tempfile.mkdtemp(prefix="exit_cost_")) / "stderr"
    for name, code in CASES.items():
        exits = []
        for _ in range(repeats):
            with stamp_file.open("w") as stderr:
                subprocess.run([sys.executable, "-c", f"{code}\nimport sys, time; sys.stderr.write(f'STAMP {{time.time()}}\\n')"],
                               stderr=stderr, check=True)
                end = time.time()
            stamp = next(line for line in stamp_file.read_text().splitlines() if line.startswith("STAMP"))
            exits.append(end - float(stamp.split()[1]))
        print(f"{name}: exit {' / '.join(f'{e:.2f}' for e in exits)} s")


if __name__ == "__main__":
    main()
