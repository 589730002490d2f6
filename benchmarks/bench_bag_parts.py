#!/usr/bin/env python3
"""Parts of the bag thread of a recorded headless UDDS run (issue 12e), each timed on the inputs a
run gives it (captured from ``run_headless(vehicle, "udds", sink=...)``), the minimum of
``--repeats`` of its thread's CPU time (what the bag thread spends; less sensitive to the load than the wall), with a digest of the outputs (two checkouts must print the same digests):

- ``recorded_fields``: ``Powertrain.recorded_fields`` of every recorded block;
- ``diagnostics``: ``diagnostic_columns`` + ``Encoder.diagnostics_rows`` of every block's /diagnostics;
- ``crc32``: the chunk CRC-32 of the bag's chunks (zlib's and the one ``hybrid_sim.bag.mcap_file`` uses).

``--compare DIR`` runs the same in a child process with ``PYTHONPATH=DIR`` (another checkout), after this one.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import time
import timeit
import zlib

import numpy as np


def _capture(vehicle: str) -> tuple[list, list]:
    """The inputs of ``recorded_fields`` and ``diagnostic_columns`` in a recorded UDDS run."""
    import hybrid_sim.interface.messages as messages
    from hybrid_sim.model.powertrain import Powertrain
    from hybrid_sim.sim.headless import run_headless

    fields_inputs: list = []
    diagnostics_inputs: list = []
    recorded_fields, diagnostic_columns = Powertrain.recorded_fields, messages.diagnostic_columns

    def spy_fields(self, snapshots, steps):
        fields_inputs.append((np.array(snapshots), np.array(steps)))
        return recorded_fields(self, snapshots, steps)

    def spy_columns(fields, clamped, loops):
        diagnostics_inputs.append(({k: (dict(v) if k == "ledger" else np.array(v)) for k, v in fields.items()},
                                   list(clamped), [dict(loop) for loop in loops]))
        return diagnostic_columns(fields, clamped, loops)

    Powertrain.recorded_fields, messages.diagnostic_columns = spy_fields, spy_columns
    try:
        run_headless(vehicle, "udds", sink=lambda *message: None)
    finally:
        Powertrain.recorded_fields, messages.diagnostic_columns = recorded_fields, diagnostic_columns
    return fields_inputs, diagnostics_inputs


def _digest(parts) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(part)
    return h.hexdigest()[:16]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicle", default="prius_gen4")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--compare", metavar="DIR")
    args = ap.parse_args()
    import hybrid_sim
    from hybrid_sim.bag import mcap_file
    from hybrid_sim.interface.encoder import Encoder
    from hybrid_sim.interface.messages import diagnostic_columns
    from hybrid_sim.model import load_params
    from hybrid_sim.model.powertrain import Powertrain

    print(f"# {os.path.dirname(hybrid_sim.__file__)} (load {os.getloadavg()[0]:.2f})")
    fields_inputs, diagnostics_inputs = _capture(args.vehicle)
    params = load_params(args.vehicle)
    pt, enc = Powertrain(params, warm_up=False), Encoder(params)

    def fields():
        return [pt.recorded_fields(snapshots, steps) for snapshots, steps in fields_inputs]

    def diagnostics():
        return [row for f, clamped, loops in diagnostics_inputs
                for row in enc.diagnostics_rows(list(range(len(loops))), diagnostic_columns(f, clamped, loops))]

    def fields_bytes(out):
        for block in out:
            for key in sorted(block):
                values = block[key].values() if key == "ledger" else [block[key]]
                yield from (np.ascontiguousarray(v, dtype=float).tobytes() for v in values)

    chunks = [os.urandom(114_000) for _ in range(2738)]  # a UDDS bag's chunks: 312 MB
    crc = getattr(mcap_file, "crc32", zlib.crc32)
    best = {name: min(timeit.repeat(f, number=1, repeat=args.repeats, timer=time.thread_time)) for name, f in
            (("recorded_fields", fields), ("diagnostics", diagnostics),
             ("crc32 zlib", lambda: [zlib.crc32(c) for c in chunks]),
             (f"crc32 mcap_file ({crc.__module__})", lambda: [crc(c) for c in chunks]))}
    digests = {"recorded_fields": _digest(fields_bytes(fields())), "diagnostics": _digest(diagnostics())}
    print(f"recorded_fields: {len(fields_inputs)} blocks {best['recorded_fields'] * 1e3:.1f} ms, "
          f"sha {digests['recorded_fields']}")
    print(f"diagnostics: {len(diagnostics_inputs)} blocks {best['diagnostics'] * 1e3:.1f} ms, sha {digests['diagnostics']}")
    for name in best:
        if name.startswith("crc32"):
            print(f"{name}: 2738 x 114 kB {best[name] * 1e3:.1f} ms")
    if args.compare:
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.compare))
        subprocess.run([sys.executable, os.path.abspath(__file__), "--vehicle", args.vehicle, "--repeats",
                        str(args.repeats)], env=env, check=True, cwd="/")


if __name__ == "__main__":
    main()
