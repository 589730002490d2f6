#!/usr/bin/env python3
"""Issue 12's single-run figures, side by side in one run (UDDS, the shipped controller):

1. headless UDDS in-process after a warm-up run, at the default 1 ms step and at 10 ms
   (the whole ``run_headless(vehicle, "udds", dt_s=...)`` call, summary included, wall and CPU
   time, median of ``--repeats``): the compiled closed loop
   (what ``run_headless`` uses for the rule strategy without a bag) and, for comparison, the Python
   loop it keeps for bags, ``ecms`` and ``dp`` (same floats: both print fuel and SOC in full);
2. whole processes, each timed from spawn to exit (imports and a warm numba cache included):
   ``hybrid-sim run --headless`` at 1 ms and at 10 ms, and a FASTSim 3.1.0 process that loads
   ``2016_TOYOTA_Prius_Two.yaml`` + ``udds.csv`` and runs ``SimDrive(veh, cyc).walk()``; beside
   them two floors: a process that imports what a headless run imports, loads the vehicle and
   makes one call of a compiled function (numba loads its cached code and initialises itself:
   the fixed cost before any run), and one that only imports numpy and numba. ``--bytecode``
   runs them with Python's bytecode cache on (in a temporary ``PYTHONPYCACHEPREFIX``, as an
   installed package has it) where the environment sets ``PYTHONDONTWRITEBYTECODE``;
   ``--compare DIR`` adds the same commands with ``PYTHONPATH=DIR`` (another checkout), interleaved;
3. ``hybrid-sim run --headless --out DIR`` (writes the bag) against the same run without ``--out``
   (wall, and the processes' CPU time, user + sys, which a loaded machine inflates less), one
   ``--out`` run per ``--bag-compression`` asked for, with the bag's size (``--bytecode`` as in 2);
   3b. the same in-process, with the bag thread's CPU; 3c. each zstd/lz4 level of mcap's C++ writer
   on a UDDS bag's chunks; 3d. a bag's set-up and close (an empty ``BagSink`` with the vehicle record):
   the first in a new process, as ``--out`` pays them, and again (``--compare`` as in 3);
4. the bag writer alone, in-process: the messages of the first 300 s of UDDS (recorded once from
   ``run_headless``) written into a new bag in one ``BagWriter.write_messages`` call (the arrays a
   ``BagSink`` given to ``run_headless`` gets: what ``--out`` does), through ``BagSink.write`` per
   message (a period per ``write_batch``) and through one ``BagWriter.write_serialized`` call each
   (the recorder's call), CPU time, median of ``--repeats``; then the bag's part of a whole
   ``run_headless`` on the same 300 s (CPU with a ``BagSink`` minus CPU without a sink, per control
   period). Run it with ``PYTHONPATH`` set to another checkout to compare two versions (a checkout
   without ``write_messages`` skips that row).

``--compare DIR`` (another checkout, e.g. ``git archive main | tar -x -C /tmp/base``) adds to
section 1 the same calls of that tree's package, in a child process that imports it, warms it up
and runs each call when asked, interleaved with this tree's repeat by repeat; and to sections 2
and 3 its processes.

``--only breakdown`` (not in the default set) splits section 1's call, per step size: its CPU time,
the compiled loop's part of it (the ``compiled.run_periods`` calls) and the rest (Python: set-up,
the series, the summary); and the plant alone, a compiled loop of ``model.kernel.advance_from_python`` over
the run's recorded commands from the same initial state (it ends on the run's fuel: checked), so
that loop minus plant is the observation, the controller and the bookkeeping.

FASTSim runs from its own interpreter (``--fastsim-python``, e.g. a venv outside the repo:
``python3 -m venv /tmp/fastsim-venv && /tmp/fastsim-venv/bin/pip install fastsim==3.1.0``); without
it the reference is reported missing. The machine is shared: the load average is printed before and
after each block.

    python benchmarks/bench_fast_runs.py --fastsim-python /tmp/fastsim-venv/bin/python
    python benchmarks/bench_fast_runs.py --quick      # 1 repeat, --out on the first 300 s of UDDS
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import load_now, machine, median  # noqa: E402

# the fixed cost of a process before any run: the imports of a headless run, the vehicle, and the
# first call of a compiled function (numba loads its cached code then, and initialises itself)
FLOOR = """
from hybrid_sim.model import load_params
import hybrid_sim.sim.headless
load_params("prius_gen4").mg2.loss_w(100.0, 10.0)
"""
NUMBA_FLOOR = "import numpy, numba"

FASTSIM_WALK = """
import warnings
warnings.filterwarnings("ignore")
import fastsim as fsim
veh = fsim.Vehicle.from_resource("2016_TOYOTA_Prius_Two.yaml")
cyc = fsim.Cycle.from_resource("udds.csv")
sd = fsim.SimDrive(veh, cyc)
sd.walk()
"""


def timed_process(argv: list[str], env: dict[str, str] | None = None, cwd: Path | None = None) -> tuple[float, float]:
    """(wall time from spawn to exit, CPU time user + sys) of one process, s; raises if it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise RuntimeError(f"{argv[:4]}... exited {r.returncode}: {r.stderr.strip().splitlines()[-1:]}")
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


# section 1's call in another checkout (--compare): warm up, then one timed call per line of stdin
COMPARE_WORKER = """
import sys, time, warnings
warnings.simplefilter("ignore")
import hybrid_sim
from hybrid_sim.sim.headless import run_headless
vehicle = sys.argv[1]
run_headless(vehicle, "udds", dt_s=0.01)
print(hybrid_sim.__file__, flush=True)
for line in sys.stdin:
    t0, c0 = time.perf_counter(), time.process_time()
    r = run_headless(vehicle, "udds", dt_s=float(line))
    print(time.perf_counter() - t0, time.process_time() - c0, repr(r.summary["fuel_g"]), repr(r.summary["soc_end"]),
          flush=True)
"""


def in_process(vehicle: str, repeats: int, python_loop: bool, compare: str | None = None) -> None:
    from hybrid_sim.sim import compiled
    from hybrid_sim.sim.headless import run_headless

    warnings.simplefilter("ignore")
    print(f"\n## 1. headless UDDS in-process after warm-up ({vehicle}), load {load_now()}")
    run_headless(vehicle, "udds", dt_s=0.01)  # warm-up: imports, numba cache, cycle file
    worker = None
    if compare:
        env = {**os.environ, "PYTHONPATH": str(Path(compare).resolve())}
        worker = subprocess.Popen([sys.executable, "-c", COMPARE_WORKER, vehicle], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, env=env, cwd=compare)  # -c: cwd first on sys.path
        assert worker.stdin is not None and worker.stdout is not None
        print(f"# [--compare]: {worker.stdout.readline().strip()}; this checkout: {sys.modules['hybrid_sim'].__file__}")
    loops = [("compiled loop", compiled.available)]
    if python_loop:
        loops.append(("Python loop", lambda: False))  # the loop run_headless keeps for bags, ecms, dp
    available = compiled.available

    def row(name: str, dt: float, walls: list[float], cpus: list[float], fuel: str, soc: str) -> None:
        target = 1.0 if dt == 0.001 else 0.2
        print(f"UDDS dt {dt * 1e3:g} ms, {name}: median {median(walls):.3f} s (min {min(walls):.3f}, "
              f"max {max(walls):.3f}, n={len(walls)}; target <= {target} s; CPU median {median(cpus):.3f} s); "
              f"fuel {fuel} g, SOC end {soc}")

    try:
        for dt in (0.001, 0.01):
            for name, choice in loops:
                compiled.available = choice
                walls, cpus, base_walls, base_cpus = [], [], [], []
                base = worker if name == "compiled loop" else None
                for _ in range(repeats):  # the whole call: set-up, the loop, the summary
                    t0, c0 = time.perf_counter(), time.process_time()
                    r = run_headless(vehicle, "udds", dt_s=dt)
                    walls.append(time.perf_counter() - t0)
                    cpus.append(time.process_time() - c0)
                    if base is not None and base.stdin is not None and base.stdout is not None:
                        base.stdin.write(f"{dt!r}\n")
                        base.stdin.flush()
                        wall, cpu, base_fuel, base_soc = base.stdout.readline().split()
                        base_walls.append(float(wall))
                        base_cpus.append(float(cpu))
                row(name, dt, walls, cpus, repr(r.summary["fuel_g"]), repr(r.summary["soc_end"]))
                if base_walls:
                    row("compiled loop [--compare]", dt, base_walls, base_cpus, base_fuel, base_soc)
    finally:
        compiled.available = available
        if worker is not None:
            worker.communicate("")
    print(f"# load {load_now()}")


def bytecode_env(prefix: Path) -> dict[str, str]:
    """This environment with Python's bytecode cache on, in ``prefix`` (as an installed package has
    it: pip compiles on install), whatever ``PYTHONDONTWRITEBYTECODE`` says here."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPYCACHEPREFIX": str(prefix)}


def _bytecode_note(bytecode: bool) -> str:
    """How sections 2 and 3 run their processes' bytecode (``--bytecode``)."""
    return ("bytecode cached (PYTHONPYCACHEPREFIX, a warm-up writes it)" if bytecode else
            f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r} as inherited")


def processes(vehicle: str, repeats: int, fastsim_python: str | None, compare: str | None, bytecode: bool) -> None:
    cli = [str(Path(sys.executable).parent / "hybrid-sim"), "run", "--headless", "--quiet", "--vehicle", vehicle,
           "--cycle", "udds"]
    cache = Path(tempfile.mkdtemp(prefix="bench_fast_runs_pyc_"))
    env = bytecode_env(cache) if bytecode else None
    trees = [("", env)]
    if compare:  # the same commands with another checkout first on the path
        trees.append((" [--compare]", {**(env or os.environ), "PYTHONPATH": compare}))
    print(f"\n## 2. whole processes, UDDS, interleaved, median of {repeats}, {_bytecode_note(bytecode)} "
          f"(load {load_now()})")
    if compare:
        print(f"# [--compare]: PYTHONPATH={compare}")
    commands: dict[str, tuple[list[str], dict[str, str] | None]] = {}
    for tag, tree_env in trees:
        commands[f"hybrid-sim run --headless (1 ms){tag}"] = (cli, tree_env)
        commands[f"hybrid-sim run --headless --dt 0.01{tag}"] = ([*cli, "--dt", "0.01"], tree_env)
        commands[f"floor: imports + vehicle + 1st compiled call{tag}"] = ([sys.executable, "-c", FLOOR], tree_env)
    commands["floor: import numpy, numba"] = ([sys.executable, "-c", NUMBA_FLOOR], env)
    if fastsim_python:
        commands["FASTSim 3.1.0 process (load + walk())"] = ([fastsim_python, "-c", FASTSIM_WALK], env)
    try:
        for argv, cmd_env in commands.values():  # warm the numba caches, the bytecode and the page cache
            timed_process(argv if argv is not cli else [*cli, "--dt", "0.01"], cmd_env, cache)
        rows: dict[str, list[float]] = {name: [] for name in commands}
        cpus: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(repeats):
            for name, (argv, cmd_env) in commands.items():
                wall, cpu_s = timed_process(argv, cmd_env, cache)  # not in a checkout: `python -c` puts the cwd first
                rows[name].append(wall)
                cpus[name].append(cpu_s)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    for name, walls in rows.items():
        print(f"{name:<57} median {median(walls):6.2f} s  (min {min(walls):.2f}, max {max(walls):.2f}); "
              f"CPU median {median(cpus[name]):.2f} s")
    if fastsim_python:
        fastsim = "FASTSim 3.1.0 process (load + walk())"
        for name in rows:
            if name.startswith("hybrid-sim"):
                print(f"RATIO {name} / FASTSim process = {median(rows[name]) / median(rows[fastsim]):.2f} wall, "
                      f"{median(cpus[name]) / median(cpus[fastsim]):.2f} CPU (target <= 2, stretch <= 1)")
    else:
        print("FASTSim: no --fastsim-python given: no reference")
    print(f"# load {load_now()}")


def bag_cost(vehicle: str, repeats: int, window_s: float | None, compare: str | None = None,
             compressions: tuple[str, ...] = ("zstd_fast",), bytecode: bool = False) -> None:
    cli = [str(Path(sys.executable).parent / "hybrid-sim"), "run", "--headless", "--quiet", "--vehicle", vehicle,
           "--cycle", "udds"]
    if window_s:
        cli += ["--window", "0", str(window_s)]
    what = f"the first {window_s:g} s of UDDS" if window_s else "UDDS"
    cache = Path(tempfile.mkdtemp(prefix="bench_fast_runs_pyc_"))
    env0 = bytecode_env(cache) if bytecode else None
    print(f"\n## 3. run --headless --out vs without, {what}, 1 ms, interleaved, median of {repeats}, "
          f"{_bytecode_note(bytecode)} (load {load_now()})")
    # (tag, env, --bag-compression or None: the tree's default) -> the --out runs; "" -> the runs without
    trees: list[tuple[str, dict[str, str] | None]] = [("", env0)]
    outs: list[tuple[str, dict[str, str] | None, str | None]] = [(f" {name}", env0, name) for name in compressions]
    if compare:  # the same commands with another checkout first on the path, its own default compression
        trees.append((" [--compare]", {**(env0 or os.environ), "PYTHONPATH": compare}))
        outs.append((" [--compare]", trees[1][1], None))
        print(f"# [--compare]: PYTHONPATH={compare}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_fast_runs_"))
    walls: dict[tuple[str, bool], list[float]] = {(tag, False): [] for tag, _ in trees}
    walls.update({(tag, True): [] for tag, _, _ in outs})
    cpus: dict[tuple[str, bool], list[float]] = {key: [] for key in walls}
    sizes: dict[str, int] = {}
    try:
        for t, (_, env) in enumerate(trees):  # warm the trees' numba caches, bytecode and the page cache
            timed_process([*cli, "--window", "0", "10"], env)
            timed_process([*cli, "--window", "0", "10", "--out", str(tmp / f"warm{t}")], env)
        for k in range(repeats):
            for tag, env in trees:
                wall, cpu_s = timed_process(cli, env)
                walls[tag, False].append(wall)
                cpus[tag, False].append(cpu_s)
                for out_tag, out_env, name in outs:
                    if out_env is not env:
                        continue
                    argv = [*cli, "--out", str(tmp / f"bag{k}{out_tag.strip()}")]
                    wall, cpu_s = timed_process(argv + (["--bag-compression", name] if name else []), env)
                    walls[out_tag, True].append(wall)
                    cpus[out_tag, True].append(cpu_s)
        for tag, _, _ in outs:
            sizes[tag] = sum(f.stat().st_size for f in (tmp / f"bag0{tag.strip()}").iterdir())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(cache, ignore_errors=True)
    for tag, env in trees:
        without, cpu_without = walls[tag, False], median(cpus[tag, False])
        print(f"without --out{tag:<14} median {median(without):6.2f} s  (min {min(without):.2f}, max {max(without):.2f}); "
              f"CPU (user + sys) {cpu_without:.2f} s")
        for out_tag, out_env, _ in outs:
            if out_env is not env:
                continue
            with_out, cpu_with = walls[out_tag, True], median(cpus[out_tag, True])
            print(f"with --out{out_tag:<17} median {median(with_out):6.2f} s  (min {min(with_out):.2f}, max "
                  f"{max(with_out):.2f}); CPU {cpu_with:.2f} s; bag {sizes[out_tag] / 1e6:.1f} MB; RATIO with / without "
                  f"= {median(with_out) / median(without):.2f} wall, {cpu_with / cpu_without:.2f} CPU (target <= 1.3); "
                  f"the CPU --out adds {cpu_with - cpu_without:.2f} s")
            paired = [w / wo for w, wo in zip(with_out, without)]  # each --out run over the run just before it
            print(f"{'':<27} paired: median of the {len(paired)} ratios (an --out run / the run without before it) "
                  f"{median(paired):.2f} (min {min(paired):.2f}, max {max(paired):.2f})")
    print(f"# load {load_now()}")


def bag_thread_cost(vehicle: str, repeats: int, compressions: tuple[str, ...]) -> None:
    """The bag thread's CPU in-process: ``time.thread_time()`` on that thread after each of its
    ``BagSink.write_messages`` calls (the thread's whole work but ``close()``), and the CPU of the
    calls the loop's thread makes once the loop is done (it writes the blocks encoded from then on),
    UDDS, 1 ms."""
    import threading

    from hybrid_sim.sim.headless import BagSink, run_headless

    warnings.simplefilter("ignore")
    thread_cpu = [0.0, 0.0]  # the bag thread's, the loop thread's writes

    class _Timed(BagSink):
        def write_messages(self, messages) -> None:
            on_loop_thread = threading.current_thread() is threading.main_thread()
            start = time.thread_time()
            super().write_messages(messages)
            if on_loop_thread:
                thread_cpu[1] += time.thread_time() - start
            else:
                thread_cpu[0] = time.thread_time()

    print(f"\n## 3b. the bag thread in-process, UDDS, 1 ms, median of {repeats} (load {load_now()})")
    tmp = Path(tempfile.mkdtemp(prefix="bench_fast_runs_"))
    run_headless(vehicle, "udds", dt_s=0.01)  # warm-up: imports, numba cache, cycle file
    rows: dict[str, list[tuple[float, ...]]] = {name: [] for name in ("no sink", *compressions)}
    try:
        for k in range(repeats):
            for name in rows:
                sink = None if name == "no sink" else _Timed(tmp / f"{name}{k}", compression=name)
                thread_cpu[:] = [0.0, 0.0]
                t0, c0 = time.perf_counter(), time.process_time()
                run_headless(vehicle, "udds", sink=sink)
                if sink is not None:
                    sink.close()
                rows[name].append((time.perf_counter() - t0, time.process_time() - c0, *thread_cpu))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for name, runs in rows.items():
        wall, cpu, bag, handed = (median([r[i] for r in runs]) for i in range(4))
        print(f"{name:<10} run_headless + close: wall {wall:.3f} s, CPU {cpu:.3f} s"
              + ("" if name == "no sink" else f"; the bag thread's CPU {bag:.3f} s, the loop thread's writes "
                                               f"after the loop {handed:.3f} s"))
    print(f"# load {load_now()}")


# section 3d's child: a bag's set-up and close in a new process (the first, as `run --out` pays them) and again
SETUP_WORKER = """
import sys, tempfile, time, warnings
from pathlib import Path
warnings.simplefilter("ignore")
from hybrid_sim.model import load_params
from hybrid_sim.sim.headless import BagSink
print(sys.modules["hybrid_sim"].__file__, flush=True)
params = load_params(sys.argv[1])
folder = Path(tempfile.mkdtemp(prefix="bench_fast_runs_setup_"))
for k in range(int(sys.argv[2])):
    t0 = time.process_time()
    sink = BagSink(folder / f"bag{k}", params=params)
    t1 = time.process_time()
    sink.close()
    print(t1 - t0, time.process_time() - t1, flush=True)
"""


def setup_cost(vehicle: str, repeats: int, compare: str | None = None, warm: int = 5) -> None:
    """A bag's fixed cost outside the run: ``BagSink(path, params=...)`` and ``close()`` of an empty bag,
    CPU time, the first in a new process (imports, type store, vehicle record: what ``run --out`` pays)
    and ``warm`` more in that process; one process per tree per repeat, interleaved."""
    trees: list[tuple[str, dict[str, str] | None]] = [("", None)]
    if compare:
        trees.append((" [--compare]", {**os.environ, "PYTHONPATH": compare}))
    print(f"\n## 3d. a bag's set-up (BagSink(path, params=...)) and close(), empty bag, CPU, median of {repeats} "
          f"processes (load {load_now()})")
    if compare:
        print(f"# [--compare]: PYTHONPATH={compare}")
    runs: dict[str, list[list[tuple[float, float]]]] = {tag: [] for tag, _ in trees}
    packages: dict[str, str] = {}
    for _ in range(repeats):
        for tag, env in trees:
            out = subprocess.run([sys.executable, "-c", SETUP_WORKER, vehicle, str(1 + warm)], capture_output=True,
                                 text=True, env=env, check=True, cwd=tempfile.gettempdir()).stdout.split("\n")
            packages[tag] = out[0]
            runs[tag].append([(float(a), float(b)) for a, b in (line.split() for line in out[1:] if line)])
    for tag, _ in trees:
        first = [r[0] for r in runs[tag]]
        again = [x for r in runs[tag] for x in r[1:]]
        print(f"# {packages[tag]}")
        print(f"set-up + close{tag:<14} first in a process {median([a for a, _ in first]) * 1e3:6.1f} + "
              f"{median([b for _, b in first]) * 1e3:5.1f} ms; again {median([a for a, _ in again]) * 1e3:5.1f} + "
              f"{median([b for _, b in again]) * 1e3:5.1f} ms")
    print(f"# load {load_now()}")


def compressor_levels(vehicle: str, repeats: int) -> None:
    """The chunks of an uncompressed UDDS bag (``BagSink(compression="none")``) compressed by each
    level mcap's C++ writer maps its CompressionLevel to (writer.inl), and decompressed: CPU, size."""
    import zlib

    import lz4.frame
    import zstandard
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    from hybrid_sim.sim.headless import BagSink, run_headless

    warnings.simplefilter("ignore")
    tmp = Path(tempfile.mkdtemp(prefix="bench_fast_runs_"))
    try:
        sink = BagSink(tmp / "b", compression="none")
        run_headless(vehicle, "udds", sink=sink)
        sink.close()
        with open(tmp / "b" / "b_0.mcap", "rb") as f:
            chunks = [r.data for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"\n## 3c. compressors on the {len(chunks)} chunks of a UDDS bag, {sum(map(len, chunks)) / 1e6:.1f} MB, "
          f"CPU median of {repeats} (load {load_now()})")
    codecs = {  # name: (compress, decompress one frame)
        "zstd 3 (zstandard's default; --bag-compression zstd)": (zstandard.ZstdCompressor(level=3).compress, None),
        "zstd 1 (mcap Default)": (zstandard.ZstdCompressor(level=1).compress, None),
        "zstd -3 (mcap Fast)": (zstandard.ZstdCompressor(level=-3).compress, None),
        "zstd -5 (mcap Fastest; zstd_fast)": (zstandard.ZstdCompressor(level=-5).compress, None),
        "lz4 0 (mcap Fast; lz4)": (lambda d: lz4.frame.compress(d, compression_level=0), lz4.frame.decompress),
        "lz4 -1 (mcap Fastest)": (lambda d: lz4.frame.compress(d, compression_level=-1), lz4.frame.decompress),
    }
    for name, (compress, decompress) in codecs.items():
        decompress = decompress or zstandard.ZstdDecompressor().decompress
        times, back = [], []
        for _ in range(repeats):
            c0 = time.process_time()
            frames = [compress(d) for d in chunks]
            times.append(time.process_time() - c0)
            c0 = time.process_time()
            assert [decompress(x) for x in frames] == chunks
            back.append(time.process_time() - c0)
        print(f"{name:<56} compress {median(times):.3f} s, {sum(map(len, frames)) / 1e6:5.1f} MB; decompress "
              f"{median(back):.3f} s")
    from hybrid_sim.bag import mcap_file

    crc = getattr(mcap_file, "crc32", zlib.crc32)  # the writer's (a tree before python-isal: zlib's)
    c0 = time.process_time()
    for d in chunks:
        crc(d)
    print(f"{f'the CRCs ({crc.__module__}.crc32, every compression)':<56} {time.process_time() - c0:.3f} s")
    print(f"# load {load_now()}")


def writer_cost(vehicle: str, repeats: int) -> None:
    from hybrid_sim.bag.writer import BagWriter
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.sim.headless import PERIOD_TOPICS, RECORDED_TOPICS, BagSink, run_headless

    window = load_cycle("udds").window(0.0, 300.0)
    messages: list[tuple[str, int, bytes]] = []
    run_headless(vehicle, window, sink=lambda *m: messages.append(m))
    bulk = hasattr(BagSink, "write_messages")
    arrays: list = []
    if bulk:
        class _Arrays(BagSink):
            def write_messages(self, table) -> None:
                arrays.append(table)

    print(f"\n## 4. the bag writer alone, {len(messages)} messages (300 s of UDDS, 1 ms), median of {repeats} "
          f"(load {load_now()}; {sys.modules[BagSink.__module__].__file__})")
    tmp = Path(tempfile.mkdtemp(prefix="bench_fast_runs_"))
    if bulk:
        capture = _Arrays(tmp / "capture")
        run_headless(vehicle, window, sink=capture)
        capture.close()
    rows: dict[str, list[float]] = {"write_messages (run --headless --out)": [], "BagSink.write per message": [],
                                    "write_serialized per message": []}
    run: dict[str, list[float]] = {"no sink": [], "BagSink": []}
    try:
        for k in range(repeats):
            if bulk:
                t0 = time.process_time()
                sink = BagSink(tmp / f"bulk{k}")
                for table in arrays:  # every block run_headless gave the sink
                    sink.write_messages(table)
                sink.close()
                rows["write_messages (run --headless --out)"].append(time.process_time() - t0)
            t0 = time.process_time()
            sink = BagSink(tmp / f"sink{k}")
            for message in messages:
                sink.write(*message)
            sink.close()
            rows["BagSink.write per message"].append(time.process_time() - t0)
            t0 = time.process_time()
            writer = BagWriter(tmp / f"single{k}")
            for topic in RECORDED_TOPICS:
                writer.add_topic(topic)
            for topic, stamp_ns, data in messages:
                writer.write_serialized(topic, data, stamp_ns, stamp_ns)
            writer.close()
            rows["write_serialized per message"].append(time.process_time() - t0)
            t0 = time.process_time()
            run_headless(vehicle, window)
            run["no sink"].append(time.process_time() - t0)
            t0 = time.process_time()
            sink = BagSink(tmp / f"run{k}")
            run_headless(vehicle, window, sink=sink if bulk else sink.write)
            sink.close()
            run["BagSink"].append(time.process_time() - t0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for name, cpus in rows.items():
        if cpus:
            print(f"{name:<38} median {median(cpus):6.3f} s CPU ({median(cpus) / len(messages) * 1e6:.2f} us per message)")
    periods = sum(1 for topic, _, _ in messages if topic == PERIOD_TOPICS[0])  # one per control period
    print(f"run_headless, 300 s: no sink {median(run['no sink']):.3f} s CPU, with a BagSink {median(run['BagSink']):.3f} s: "
          f"the bag {(median(run['BagSink']) - median(run['no sink'])) / periods * 1e6:.1f} us per period")
    print(f"# load {load_now()}")


def breakdown(vehicle: str, repeats: int) -> None:
    import numpy as np

    from hybrid_sim import jit
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.model import Powertrain, load_params
    from hybrid_sim.model import kernel as mk
    from hybrid_sim.sim import compiled
    from hybrid_sim.sim.headless import run_headless, steps_per_period

    @jit.compile
    def plant_loop(P, S, eng_w, eng_t, ocv_s, ocv_v, Y, dirs, flags, wk, c, out, commands, n_sub):
        for k in range(commands.shape[0]):
            mk.advance_from_python(P, S, eng_w, eng_t, ocv_s, ocv_v, commands[k, 0], commands[k, 1], commands[k, 2],
                                   commands[k, 3], commands[k, 4] == 1.0, n_sub, Y, dirs, flags, wk, c, out)

    warnings.simplefilter("ignore")
    print(f"\n## breakdown of section 1's call ({vehicle}), CPU, median of {repeats} (load {load_now()})")
    run_periods = compiled.run_periods
    loop_cpu = [0.0]

    def timed_periods(*args):
        c0 = time.process_time()
        k = run_periods(*args)
        loop_cpu[0] += time.process_time() - c0
        return k

    p = load_params(vehicle)
    soc0 = ControllerSettings().energy.soc_target
    try:
        for dt in (0.001, 0.01):
            compiled.run_periods = timed_periods
            run = run_headless(vehicle, "udds", dt_s=dt)  # warm-up
            whole, loop = [], []
            for _ in range(repeats):
                loop_cpu[0] = 0.0
                c0 = time.process_time()
                run = run_headless(vehicle, "udds", dt_s=dt)
                whole.append(time.process_time() - c0)
                loop.append(loop_cpu[0])
            compiled.run_periods = run_periods
            commands = np.ascontiguousarray(run.command_efforts[:-1])  # the last answers the end: not applied
            plant, fuel = [], None
            for _ in range(repeats + 1):  # the first compiles or loads plant_loop
                pt = Powertrain(p, dt_s=dt)
                pt.reset(soc=soc0)
                arrays = pt.kernel_arrays()
                arrays[-1][0:4] = 0.0  # the applied torques of the reset state (as sim.headless)
                c0 = time.process_time()
                plant_loop(*arrays, commands, steps_per_period(dt))
                plant.append(time.process_time() - c0)
                fuel = float(arrays[6][0][mk.Y_FUEL_G])
            plant = plant[1:]
            n = len(commands)
            print(f"dt {dt * 1e3:g} ms: whole call {median(whole):.3f} s = compiled loop {median(loop):.3f} s + rest "
                  f"{median(whole) - median(loop):.3f} s; plant alone {median(plant):.3f} s "
                  f"({median(plant) / (n * steps_per_period(dt)) * 1e6:.3f} us per step; fuel {fuel!r} g, the run's "
                  f"{run.summary['fuel_g']!r}: {'same' if fuel == run.summary['fuel_g'] else 'DIFFERENT'}); loop - plant "
                  f"{(median(loop) - median(plant)) / n * 1e6:.2f} us per period")
    finally:
        compiled.run_periods = run_periods
    print(f"# load {load_now()}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicle", default="prius_gen4", help="default prius_gen4 (the FASTSim Prius Two)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--fastsim-python", help="interpreter with fastsim 3.1.0 installed")
    ap.add_argument("--quick", action="store_true", help="1 repeat; --out on the first 300 s of UDDS")
    ap.add_argument("--only", choices=("inprocess", "processes", "bag", "bagthread", "setup", "levels", "writer",
                                       "breakdown"),
                    action="append")
    ap.add_argument("--bag-compression", action="append", metavar="NAME",
                    help="sections 3 and 3b: a --bag-compression to run (repeatable; default zstd_fast)")
    ap.add_argument("--no-python-loop", action="store_true", help="section 1 without the Python loop's figures")
    ap.add_argument("--compare", metavar="DIR", help="sections 1, 2 and 3 also run with PYTHONPATH=DIR "
                                                      "(another checkout), interleaved")
    ap.add_argument("--bytecode", action="store_true", help="sections 2 and 3's processes with a bytecode cache (in a temporary "
                                                            "PYTHONPYCACHEPREFIX), even where PYTHONDONTWRITEBYTECODE is set")
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    print("# bench_fast_runs: issue 12 single-run figures, side by side in one run")
    print(f"# machine: {machine()}")
    only = set(args.only or ("inprocess", "processes", "bag", "bagthread", "setup", "levels", "writer"))
    compressions = tuple(args.bag_compression or ("zstd_fast",))
    if "inprocess" in only:
        in_process(args.vehicle, repeats, not args.no_python_loop, args.compare)
    if "processes" in only:
        processes(args.vehicle, repeats, args.fastsim_python, args.compare, args.bytecode)
    if "bag" in only:
        bag_cost(args.vehicle, repeats, 300.0 if args.quick else None, args.compare, compressions, args.bytecode)
    if "bagthread" in only:
        bag_thread_cost(args.vehicle, repeats, compressions)
    if "setup" in only:
        setup_cost(args.vehicle, repeats, args.compare)
    if "levels" in only:
        compressor_levels(args.vehicle, repeats)
    if "writer" in only:
        writer_cost(args.vehicle, repeats)
    if "breakdown" in only:
        breakdown(args.vehicle, repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
