#!/usr/bin/env bash
# Every figure of benchmarks/README.md's table, one script after the other (about 15-20 minutes on
# 2 cores): bash benchmarks/run_all.sh [OUT_DIR] [PYTHON]   (defaults: /tmp/hybrid_sim_bench, .venv)
# Each script isolates itself from the network before it starts rclpy. Optional benchmark
# dependencies: pip install -r benchmarks/requirements.txt (FASTSim for bench_headless.py).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-/tmp/hybrid_sim_bench}"
py="${2:-$root/.venv/bin/python}"
mkdir -p "$out"
cd "$root"
run() {  # run NAME SCRIPT ARGS...
    local name="$1"; shift
    echo "== $name: $*" >&2
    "$py" "$@" >"$out/$name.txt" 2>&1 || echo "   (exit $?)" >&2
}
uptime >"$out/00_uptime.txt"
run 01_model_step benchmarks/bench_model_step.py --quick --no-profile
run 02_headless benchmarks/bench_headless.py
run 03_roundtrip benchmarks/bench_roundtrip.py
run 04_lockstep benchmarks/bench_lockstep.py --composed --composed-transport both
run 05_batch benchmarks/bench_batch.py --quick
run 06a_realtime_1k benchmarks/bench_realtime.py --duration-s 60
run 06b_realtime_100_fifo benchmarks/bench_realtime.py --duration-s 60 --publish-rate-hz 100 --realtime-priority 80
run 07_recorder benchmarks/bench_recorder.py
run 08_analysis benchmarks/bench_analysis.py
run 09_dds_publish benchmarks/experiments/dds_publish_cost.py
run 10_platform benchmarks/experiments/platform_latency.py
uptime >>"$out/00_uptime.txt"
echo "figures in $out" >&2
