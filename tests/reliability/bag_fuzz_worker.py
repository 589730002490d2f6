"""Worker of the bag fuzz test (run as a separate process so that a crash of the interpreter or a
hang is caught by the parent): mutate a small MCAP bag N times and feed every mutant to the analysis
(``load_run`` + ``compute``), the bag reader (``iter_messages`` decoding every message, strict and
tolerating truncation) and ``read_bag_info``; truncated mutants also go through ``repair_bag``.

    python bag_fuzz_worker.py BAG.mcap WORKDIR SEED N PER_CASE_TIMEOUT_S

Prints one JSON object per line and mutant: ``{"i", "kind", "results": {stage: outcome}, "wall_s"}``;
an outcome is ``"ok"``, the name of a documented error class (``AnalysisError``, a ``BagError``
subclass), or ``"UNEXPECTED <Type>: <message>"`` / ``"HANG"``.
"""

from __future__ import annotations

import json
import random
import shutil
import signal
import sys
import time
import warnings
from pathlib import Path


class Hang(BaseException):
    pass


def _alarm(signum, frame):  # noqa: ARG001
    raise Hang()


def mutate(data: bytes, rng: random.Random) -> tuple[str, bytes]:
    buf = bytearray(data)
    n = len(buf)
    r = rng.random()
    if r < 0.15:  # truncation at a random offset
        cut = rng.randrange(0, n)
        return f"truncate@{cut}", bytes(buf[:cut])
    if r < 0.25:  # a run of random bytes overwritten
        start = rng.randrange(0, n)
        length = rng.randint(1, 64)
        buf[start:start + length] = bytes(rng.getrandbits(8) for _ in range(min(length, n - start)))
        return f"overwrite@{start}+{length}", bytes(buf)
    if r < 0.32:  # bytes inserted or deleted (shifts the framing)
        start = rng.randrange(0, n)
        if rng.random() < 0.5:
            return f"delete@{start}", bytes(buf[:start] + buf[start + rng.randint(1, 16):])
        return f"insert@{start}", bytes(buf[:start] + bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 16))) + buf[start:])
    # byte flips: anywhere, or in the header/records area, or in the summary/footer area
    where = rng.random()
    if where < 0.5:
        lo, hi = 0, n
    elif where < 0.75:
        lo, hi = 0, min(n, 2048)
    else:
        lo, hi = max(0, n - 8192), n
    flips = rng.randint(1, 8)
    offsets = sorted(rng.randrange(lo, hi) for _ in range(flips))
    for off in offsets:
        buf[off] ^= 1 << rng.randrange(8)
    return "flip@" + ",".join(map(str, offsets)), bytes(buf)


def main() -> int:
    bag, workdir, seed, n, per_case = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
    warnings.simplefilter("ignore")
    from hybrid_sim.analysis import AnalysisError, compute, load_run
    from hybrid_sim.bag.errors import BagError
    from hybrid_sim.bag.reader import iter_messages, read_bag_info
    from hybrid_sim.bag.repair import repair_bag

    original = bag.read_bytes()
    rng = random.Random(seed)
    signal.signal(signal.SIGALRM, _alarm)
    workdir.mkdir(parents=True, exist_ok=True)

    def analysis(p: Path) -> None:
        compute(load_run(p))

    def reader(p: Path) -> None:  # strict: a damaged file must raise BagReadError
        for _ in iter_messages(p, decode=True):
            pass

    def tolerant(p: Path) -> None:  # stops at the first bad record, yields what came before
        for _ in iter_messages(p, decode=True, allow_truncated=True):
            pass

    def info(p: Path) -> None:
        read_bag_info(p)

    def repair(p: Path) -> None:
        d = p.parent / "repair"
        if d.exists():
            shutil.rmtree(d)
        d.mkdir()
        target = d / p.name
        shutil.copyfile(p, target)
        repair_bag(target, keep_original=False)
        for _ in iter_messages(target, decode=True):  # a repaired file must read completely
            pass

    stages = [("analysis", analysis, (AnalysisError,)), ("reader", reader, (BagError,)),
              ("tolerant", tolerant, (BagError,)), ("info", info, (BagError,))]
    for i in range(n):
        kind, data = mutate(original, rng)
        case = workdir / f"case{i % 2}" / "mutant_0.mcap"
        case.parent.mkdir(exist_ok=True)
        case.write_bytes(data)
        results = {}
        t0 = time.monotonic()
        todo = stages + ([("repair", repair, (BagError,))] if kind.startswith("truncate") else [])
        for name, fn, documented in todo:
            if name == "tolerant" and results.get("reader") == "ok":
                results[name] = "ok (same as strict)"  # the strict read covered the whole file
                continue
            signal.setitimer(signal.ITIMER_REAL, per_case)
            try:
                fn(case)
                results[name] = "ok"
            except Hang:
                results[name] = "HANG"
            except documented as exc:
                results[name] = type(exc).__name__
            except Exception as exc:  # noqa: BLE001 - this is what the fuzz looks for
                results[name] = f"UNEXPECTED {type(exc).__name__}: {str(exc)[:200]}"
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
        if any(v.startswith(("UNEXPECTED", "HANG")) for v in results.values()):
            shutil.copyfile(case, workdir / f"unexpected_{i}.mcap")  # kept for the bug report
        print(json.dumps({"i": i, "kind": kind, "results": results, "wall_s": round(time.monotonic() - t0, 4)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
