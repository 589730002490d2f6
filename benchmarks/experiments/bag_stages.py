#!/usr/bin/env python3
"""Micro-experiment: the thread CPU of each stage of a recorded headless UDDS run's bag work
(``run_headless(sink=BagSink(...))``, 1 ms, prius_gen4), by wrappers on the stages' functions
(``time.thread_time()`` around each call, summed, per run): the encoder's ``*_rows``,
``Powertrain.recorded_fields``, the message columns, ``MessageArrays.interleave``, the writer's
records, message indexes, chunks, zstd and CRC. A stage's figure includes the stages it calls.
A warm-up run with a bag first (numba's cache, the page cache). ROS-free.

    python benchmarks/experiments/bag_stages.py [RUNS]
"""

from __future__ import annotations

import collections
import functools
import shutil
import sys
import tempfile
import time
from pathlib import Path

import hybrid_sim.sim.headless as headless
from hybrid_sim.bag import mcap_file, writer
from hybrid_sim.interface import encoder, messages
from hybrid_sim.model import load_params, powertrain

cpu: collections.Counter[str] = collections.Counter()


def timed(owner, name: str, label: str | None = None) -> None:
    """Replace ``owner.name`` by a wrapper adding its calls' thread CPU to ``cpu[label]``."""
    function = getattr(owner, name)

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        start = time.thread_time()
        try:
            return function(*args, **kwargs)
        finally:
            cpu[label or name] += time.thread_time() - start

    setattr(owner, name, wrapper)


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    for name in [n for n in dir(encoder.Encoder) if n.endswith("_rows")]:
        timed(encoder.Encoder, name, f"Encoder.{name}")
    timed(powertrain.Powertrain, "recorded_fields")
    for name in ("joint_columns", "battery_columns", "fuel_columns", "ledger_columns", "diagnostic_columns"):
        timed(messages, name)
    interleave = writer.MessageArrays.interleave.__func__

    def timed_interleave(cls, *args, **kwargs):
        start = time.thread_time()
        try:
            return interleave(cls, *args, **kwargs)
        finally:
            cpu["MessageArrays.interleave"] += time.thread_time() - start

    writer.MessageArrays.interleave = classmethod(timed_interleave)
    timed(writer.BagWriter, "write_messages", "BagWriter.write_messages")
    timed(mcap_file, "_message_records")
    timed(mcap_file, "crc32")
    for name in ("_write_chunks", "_write_chunk", "_append_records", "_close_chunk"):
        timed(mcap_file.McapFile, name, f"McapFile.{name}")
    make_zstd = mcap_file._zstd

    def zstd(level: int):
        make = make_zstd(level)

        def make_timed():
            compress = make()

            def timed_compress(data):
                start = time.thread_time()
                try:
                    return compress(data)
                finally:
                    cpu["zstd compress"] += time.thread_time() - start

            return timed_compress

        return make_timed

    mcap_file.COMPRESSIONS["zstd_fast"] = ("zstd", zstd(-5))
    params = load_params("prius_gen4")
    folder = Path(tempfile.mkdtemp(prefix="bag_stages_"))
    try:
        for run in range(runs + 1):  # run 0 warms up
            if run == 1:
                cpu.clear()
            sink = headless.BagSink(folder / f"bag{run}", params=params)
            headless.run_headless(params, "udds", sink=sink)
            sink.close()
            shutil.rmtree(folder / f"bag{run}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"# thread CPU per recorded UDDS run (1 ms, prius_gen4), mean of {runs} runs")
    for label, seconds in sorted(cpu.items(), key=lambda item: -item[1]):
        print(f"{label:34s} {seconds / runs * 1000:7.1f} ms")


if __name__ == "__main__":
    main()
