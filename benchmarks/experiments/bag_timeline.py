#!/usr/bin/env python3
"""Micro-experiment: who waits for whom in a recorded headless UDDS run (1 ms, prius_gen4), against
the same run without a bag just before it: the compiled loop's calls (wall and thread CPU), the bag
thread's block encodes and writes, and the writes the loop's thread takes over once the loop is
done, with what happened after the loop's last call. The bag's work keeps up when the bag thread's
CPU (encodes + its writes) is below the loop's. ROS-free.

    python benchmarks/experiments/bag_timeline.py [RUNS]
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import hybrid_sim.sim.headless as headless
from hybrid_sim.model import load_params
from hybrid_sim.sim import compiled

events: list[tuple[str, float, float, float]] = []  # (what, start, end, thread CPU)


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    run_periods, recorded_messages, write_messages = (compiled.run_periods, headless._recorded_messages,
                                                      headless._write_messages)

    def timed_run_periods(*args):
        start, cpu = time.perf_counter(), time.thread_time()
        k = run_periods(*args)
        events.append(("loop", start, time.perf_counter(), time.thread_time() - cpu))
        return k

    def timed_recorded_messages(*args):
        blocks = recorded_messages(*args)
        while True:
            start, cpu = time.perf_counter(), time.thread_time()
            try:
                block = next(blocks)
            except StopIteration:
                return
            events.append(("encode", start, time.perf_counter(), time.thread_time() - cpu))
            yield block

    def timed_write_messages(sink, block):
        start, cpu = time.perf_counter(), time.thread_time()
        write_messages(sink, block)
        on = "bag thread" if threading.current_thread().name.startswith("hybrid_sim") else "loop's thread"
        events.append((f"write on the {on}", start, time.perf_counter(), time.thread_time() - cpu))

    compiled.run_periods = timed_run_periods
    headless._recorded_messages, headless._write_messages = timed_recorded_messages, timed_write_messages
    params = load_params("prius_gen4")
    folder = Path(tempfile.mkdtemp(prefix="bag_timeline_"))
    kinds = ("loop", "encode", "write on the bag thread", "write on the loop's thread")
    try:
        sink = headless.BagSink(folder / "warm", params=params)
        headless.run_headless(params, "udds", sink=sink)
        sink.close()
        for run in range(runs):
            events.clear()
            start = time.perf_counter()
            headless.run_headless(params, "udds")
            alone = time.perf_counter() - start
            loop_cpu = sum(e[3] for e in events if e[0] == "loop")
            events.clear()
            start = time.perf_counter()
            sink = headless.BagSink(folder / f"bag{run}", params=params)
            opened = time.perf_counter()
            headless.run_headless(params, "udds", sink=sink)
            ran = time.perf_counter()
            sink.close()
            closed = time.perf_counter()
            shutil.rmtree(folder / f"bag{run}")
            loop_end = max(e[2] for e in events if e[0] == "loop")
            print(f"run {run + 1}: without a bag {alone:.3f} s (loop CPU {loop_cpu:.3f} s); with: set-up "
                  f"{opened - start:.3f} s, run {ran - opened:.3f} s, close {closed - ran:.3f} s, the loop's last "
                  f"call ends at {loop_end - opened:.3f} s")
            for kind in kinds:
                chosen = [e for e in events if e[0] == kind]
                after = [e for e in chosen if e[1] >= loop_end]
                print(f"  {kind:27s} {len(chosen):3d} calls, wall {sum(e[2] - e[1] for e in chosen):.3f} s, "
                      f"CPU {sum(e[3] for e in chosen):.3f} s; after the loop: {len(after)} calls, "
                      f"wall {sum(e[2] - e[1] for e in after):.3f} s")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
