#!/usr/bin/env python3
"""Wall time of ``hybrid-sim analyze`` on a 1-hour bag with the simulator's topics at 100 Hz
(target <= 10 s).

    python benchmarks/bench_analysis.py            # 1 h bag (synthesized once, cached), 3 runs
    python benchmarks/bench_analysis.py --quick    # 10 min bag, 1 run, extrapolated x6
    python benchmarks/bench_analysis.py --report   # also time `analyze --report DIR` (PNG + HTML)

The bag is written with ``rosbags`` (a foreign writer: none of this project's recording code) by the
analysis engineer's synthetic generator ``tests/analysis/synthetic_bag.py`` (every topic of
``hybrid_sim.interface.topics``: 10 topics, ~3.2 M messages for 1 h, zstd), and kept in
``--cache-dir`` (default /tmp/hybrid_sim_bench_cache) so that a re-run only times the analysis. The
timed command is the CLI in a fresh interpreter (``python -c "from hybrid_sim.cli import main; main()" analyze BAG``, what the ``hybrid-sim`` entry point runs), as a
user runs it: start-up and imports are included.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CLI, REPO, child_env, machine  # noqa: E402


def ensure_bag(cache: Path, duration_s: float) -> tuple[Path, float | None, int | None]:
    """The cached bag of ``duration_s`` (synthesized if missing): (path, synthesis s or None, messages)."""
    path = cache / f"synthetic_{int(duration_s)}s_100hz"
    if (path / "metadata.yaml").exists():
        return path, None, None
    sys.path.insert(0, str(REPO / "tests" / "analysis"))
    from synthetic_bag import write_synthetic_bag  # the analysis engineer's generator (rosbags writer)

    cache.mkdir(parents=True, exist_ok=True)
    tmp = cache / (path.name + f".partial{os.getpid()}")
    t0 = time.perf_counter()
    expected = write_synthetic_bag(tmp, duration_s=duration_s, rate_hz=100.0)
    took = time.perf_counter() - t0
    tmp.rename(path)
    return path, took, sum(expected.counts.values())


def time_cli(bag: Path, extra: list[str]) -> tuple[float, int, str]:
    cmd = [*CLI, "analyze", str(bag), *extra]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=child_env(), capture_output=True, text=True, timeout=600)
    return time.perf_counter() - t0, r.returncode, (r.stdout + r.stderr)[-600:]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--report", action="store_true", help="also time analyze --report DIR")
    ap.add_argument("--cache-dir", default="/tmp/hybrid_sim_bench_cache")
    args = ap.parse_args(argv)
    duration = args.duration_s or (600.0 if args.quick else 3600.0)
    repeats = args.repeats or (1 if args.quick else 3)
    print(f"# bench_analysis: hybrid-sim analyze on a {duration / 60:g} min bag, 100 Hz state, all topics")
    print(f"# machine: {machine()}")
    bag, synth_s, n_msgs = ensure_bag(Path(args.cache_dir), duration)
    size = sum(f.stat().st_size for f in bag.iterdir())
    print(f"bag {bag} ({size / 1e6:.0f} MB" + (f", {n_msgs} messages, synthesized in {synth_s:.0f} s" if synth_s else ", cached")
          + ")")
    scale = 3600.0 / duration
    walls = []
    for _ in range(repeats):
        wall, code, tail = time_cli(bag, [])
        if code != 0:
            print(f"analyze failed (exit {code}): {tail}")
            return 1
        walls.append(wall)
    med = statistics.median(walls)
    t_import, code, _ = time_cli(Path("/nonexistent-bag"), [])
    note = (f"; extrapolated to 1 h: {t_import + (med - t_import) * scale:.2f} s" if scale != 1.0 else "")
    print(f"ANALYZE wall (fresh interpreter, CLI): median {med:.2f} s (min {min(walls):.2f}, max {max(walls):.2f}, "
          f"n={repeats}){note} (target <= 10 s for 1 h)")
    print(f"# of which start-up (CLI on a missing bag, exits with an error): {t_import:.2f} s")
    if args.report:
        import tempfile

        out = tempfile.mkdtemp(prefix="bench_analysis_report_")
        wall, code, tail = time_cli(bag, ["--report", out])
        print(f"analyze --report: {wall:.2f} s (exit {code})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
