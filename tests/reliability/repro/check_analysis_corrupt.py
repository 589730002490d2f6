"""Repro of the open analysis bug (see README.md): every mutant here must give AnalysisError.
Not a pytest test on purpose (it fails until the analysis code is fixed)."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
warnings.simplefilter("ignore")

from hybrid_sim.analysis import AnalysisError, compute, load_run  # noqa: E402

bad = 0
for path in sorted(Path(__file__).resolve().parent.glob("*.mcap")):
    try:
        compute(load_run(path))
        outcome = "ok (no error)"
    except AnalysisError as exc:
        outcome = f"AnalysisError: {exc}"
    except Exception as exc:  # noqa: BLE001
        outcome = f"BUG {type(exc).__name__}: {exc}"
        bad += 1
    print(f"{path.name}: {outcome[:200]}")
sys.exit(1 if bad else 0)
