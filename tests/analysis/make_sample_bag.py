"""Regenerate ``bags/sample/`` (the tracked sample bag) and the figures its run printed.

    python tests/analysis/make_sample_bag.py

Runs ``hybrid-sim run --headless --cycle tests/analysis/data/sample_cycle.csv --out bags/sample --json``
(a 10.3 s launch (EV) → engine start → cruise at 9.5 m/s → regenerative braking to rest, Gen 2
Prius) and stores the run's JSON summary in ``tests/analysis/data/sample_expected.json``;
``test_sample_bag.py`` checks that the analysis of the bag reproduces it.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CYCLE = REPO / "tests" / "analysis" / "data" / "sample_cycle.csv"
EXPECTED = REPO / "tests" / "analysis" / "data" / "sample_expected.json"
BAG = REPO / "bags" / "sample"


def main() -> int:
    if BAG.exists():
        shutil.rmtree(BAG)
    cmd = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())",
           "run", "--headless", "--cycle", str(CYCLE.relative_to(REPO)), "--vehicle", "prius_gen2",
           "--out", str(BAG.relative_to(REPO)), "--json", "--quiet"]
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if p.returncode != 0:
        print(p.stderr, file=sys.stderr)
        return p.returncode
    summary = json.loads(p.stdout)
    summary.pop("wall_s", None)
    EXPECTED.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    size = sum(f.stat().st_size for f in BAG.iterdir())
    print(f"{BAG}: {size / 1024:.0f} KiB; expected figures in {EXPECTED}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
