#!/usr/bin/env python3
"""Sustained sensor_msgs/JointState messages per second written by the recorder node with no loss
(published count = recorded count), target >= 20,000 msg/s.

A publisher process sends /powertrain/joint_states (5 joints, the graph's STATE QoS: reliable,
keep-last, depth from hybrid_sim.nodes.qos or --pub-depth) in stages of increasing rate, each for ``--stage-s`` seconds with a pause between
stages; the recorder (``hybrid_sim.nodes.recorder_node``, zstd, its defaults) records only that
topic. The bag is read afterwards and every stage's recorded count compared with its published
count (the stage is in header.stamp.sec, the sequence in nanosec).

    python benchmarks/bench_recorder.py             # stages 1k..40k msg/s (15k, 25k, 30k too), 5 s each
    python benchmarks/bench_recorder.py --quick     # 2 s each

The publisher sends pre-serialized CDR bytes (``Publisher.publish(bytes)``) so that it is not the
bottleneck; the achieved publish rate of each stage is printed beside the target. Runs under
``python -m hybrid_sim.isolation``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import child_env, ensure_isolated, load_now, machine, stop_process  # noqa: E402

from hybrid_sim.interface import topics  # noqa: E402

DEFAULT_RATES = (1000, 2000, 5000, 10000, 15000, 20000, 25000, 30000, 40000)
_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def thread_cpu(pid: int) -> dict[str, list[float]]:
    """CPU seconds (user + system), context switches (voluntary, involuntary) and seconds spent
    runnable but waiting for a CPU (``schedstat``) of every thread of ``pid``, summed by thread
    name (``/proc/<pid>/task``)."""
    out: dict[str, list[float]] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            stat = (task / "stat").read_text()
            status = (task / "status").read_text()
            sched = (task / "schedstat").read_text().split()
        except OSError:
            continue  # the thread ended meanwhile
        comm = stat[stat.index("(") + 1:stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2:].split()
        cpu = (int(fields[11]) + int(fields[12])) * _TICK_S
        vol = invol = 0
        for line in status.splitlines():
            if line.startswith("voluntary_ctxt_switches"):
                vol = int(line.split()[1])
            elif line.startswith("nonvoluntary_ctxt_switches"):
                invol = int(line.split()[1])
        acc = out.setdefault("main" if task.name == str(pid) else comm, [0.0, 0, 0, 0.0])
        acc[0] += cpu
        acc[1] += vol
        acc[2] += invol
        acc[3] += int(sched[1]) * 1e-9
    return out


def _state_depth() -> int:
    from hybrid_sim.nodes import qos

    return qos.STATE.depth


def shm_profile_variant(dest: Path, port_queue_capacity: int = 0, segment_size: int = 0, heartbeat_ms: float = 0) -> Path:
    """A copy of the packaged SHM-only Fast DDS profile (still SHM only, builtin transports off) with
    another ``port_queue_capacity`` (descriptors a receiving port holds, default 512) and/or
    ``segment_size`` (a participant's send segment, default 512 KiB) of its SHM transport."""
    from hybrid_sim.isolation import PROFILE_PATH, shm_only_profile_active

    text = PROFILE_PATH.read_text()
    extra = ""
    if segment_size:
        extra += f"<segment_size>{segment_size}</segment_size>"
    if port_queue_capacity:
        extra += f"<port_queue_capacity>{port_queue_capacity}</port_queue_capacity>"
    marker = "<type>SHM</type>"
    assert marker in text, "unexpected profile layout"
    text = text.replace(marker, marker + extra, 1)
    if heartbeat_ms:  # default data writer profile: reliable heartbeat period (Fast DDS default 3 s)
        sec, nsec = divmod(int(heartbeat_ms * 1e6), 1_000_000_000)
        writer = ('<data_writer profile_name="bench_writer" is_default_profile="true"><times><heartbeatPeriod>'
                  f'<sec>{sec}</sec><nanosec>{nsec}</nanosec></heartbeatPeriod></times></data_writer>')
        text = text.replace("</profiles>", writer + "</profiles>", 1)
    dest.write_text(text)
    if not shm_only_profile_active({"FASTRTPS_DEFAULT_PROFILES_FILE": str(dest)}):
        raise RuntimeError(f"profile variant {dest} is not SHM-only")
    return dest


def _gaps(received: set[int], published: int) -> str:
    """Where a stage lost messages: the runs of missing sequence numbers (how long each hole is
    tells whether a queue of a known depth overflowed or single messages went missing)."""
    runs = []
    start = None
    for seq in range(published + 1):
        missing = seq < published and seq not in received
        if missing and start is None:
            start = seq
        elif not missing and start is not None:
            runs.append((start, seq - start))
            start = None
    sizes = sorted(n for _, n in runs)
    shown = ", ".join(f"{n}@{s}" for s, n in runs[:12]) + (" ..." if len(runs) > 12 else "")
    return f"{len(runs)} holes (sizes min/median/max {sizes[0]}/{sizes[len(sizes) // 2]}/{sizes[-1]}): {shown}" if runs else ""


def publisher_main(rates: list[int], stage_s: float, pause_s: float, depth: int) -> int:
    """Child: publish the stages, print one JSON line per stage (published count, achieved rate)."""
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hybrid_sim.nodes import qos

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    profile = qos.STATE
    if depth and depth != profile.depth:  # --pub-depth: same profile, another writer history depth
        from rclpy.qos import QoSProfile

        profile = QoSProfile(history=qos.STATE.history, depth=depth, reliability=qos.STATE.reliability,
                             durability=qos.STATE.durability)
    pub = node.create_publisher(JointState, topics.JOINT_STATES, profile)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            print(json.dumps({"error": "recorder not discovered in 30 s"}), flush=True)
            return 1
        time.sleep(0.05)
    time.sleep(1.0)
    msg = JointState()
    msg.name = list(topics.JOINT_NAMES)
    msg.position = [0.1, 0.2, 0.3, 0.4, 0.5]
    msg.velocity = [10.0, 20.0, 30.0, 40.0, 50.0]
    msg.effort = [1.0, 0.0, 3.0, 4.0, 5.0]
    # pre-serialize: only the stamp changes; build bytes per message cheaply by serializing a
    # template per stage and patching the 8 stamp bytes (CDR header 4 bytes, then sec, nanosec)
    import struct

    try:
        for stage, rate in enumerate(rates, start=1):
            msg.header.stamp.sec = stage
            msg.header.stamp.nanosec = 0
            template = bytearray(serialize_message(msg))
            n_total = int(rate * stage_s)
            batch = max(1, rate // 1000)
            period = batch / rate
            sent = 0
            c0 = time.process_time()
            t0 = time.perf_counter()
            next_t = t0
            while sent < n_total:
                for _ in range(min(batch, n_total - sent)):
                    struct.pack_into("<I", template, 8, sent)
                    pub.publish(bytes(template))
                    sent += 1
                next_t += period
                delay = next_t - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            took = time.perf_counter() - t0
            cpu_s = time.process_time() - c0
            print(json.dumps({"stage": stage, "rate": rate, "published": sent, "achieved": sent / took, "cpu_s": cpu_s}),
                  flush=True)
            time.sleep(pause_s)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rates", default=",".join(map(str, DEFAULT_RATES)))
    ap.add_argument("--stage-s", type=float, default=None)
    ap.add_argument("--pause-s", type=float, default=2.0)
    ap.add_argument("--compression", default="zstd")
    ap.add_argument("--executor", choices=("node", "events"), default="node",
                    help="node: the recorder node's own main(); events: the same node class "
                         "spun by EventsExecutor (benchmarks/experiments/recorder_events.py)")
    ap.add_argument("--pub-depth", type=int, default=0,
                    help="publisher history depth (0 = the graph STATE QoS depth; larger separates recorder "
                         "throughput from writer-side overwrites)")
    ap.add_argument("--recorder-depth", type=int, default=0,
                    help="the recorder's queue_depth parameter (reader queue per topic; 0 = its default)")
    ap.add_argument("--recorder-port-queue", type=int, default=0,
                    help="experiment: the recorder's SHM port_queue_capacity (profile variant, still SHM only; default 512)")
    ap.add_argument("--pub-segment", type=int, default=0,
                    help="experiment: the publisher's SHM segment_size in bytes (profile variant; default 512 KiB)")
    ap.add_argument("--pub-heartbeat-ms", type=float, default=0,
                    help="experiment: the publisher's reliable heartbeat period, ms (profile variant; Fast DDS default 3000)")
    ap.add_argument("--publisher", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    ensure_isolated()
    rates = [int(x) for x in args.rates.split(",")]
    stage_s = args.stage_s or (2.0 if args.quick else 5.0)
    if args.publisher:
        return publisher_main(rates, stage_s, args.pause_s, args.pub_depth)
    print("# bench_recorder: JointState on /powertrain/joint_states (STATE QoS) -> recorder node (MCAP, "
          f"{args.compression}, executor {args.executor}, queue_depth {args.recorder_depth or 'default'}), "
          f"publisher depth {args.pub_depth or _state_depth()}, "
          f"stages of {stage_s:g} s")
    print(f"# machine: {machine()}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_recorder_"))
    name = f"rec_{os.getpid()}"
    env = child_env()
    rec_env, pub_env = dict(env), dict(env)
    from hybrid_sim.isolation import PROFILE_ENV

    if args.recorder_port_queue:
        rec_env[PROFILE_ENV] = str(shm_profile_variant(tmp / "recorder_profile.xml", port_queue_capacity=args.recorder_port_queue))
        print(f"# recorder SHM port_queue_capacity {args.recorder_port_queue}")
    if args.pub_segment or args.pub_heartbeat_ms:
        pub_env[PROFILE_ENV] = str(shm_profile_variant(tmp / "publisher_profile.xml", segment_size=args.pub_segment,
                                                       heartbeat_ms=args.pub_heartbeat_ms))
        print(f"# publisher SHM segment_size {args.pub_segment or 'default'}, heartbeat period "
              f"{args.pub_heartbeat_ms or 'default'} ms")
    rec_cmd = ([sys.executable, "-m", "hybrid_sim.nodes.recorder_node"] if args.executor == "node" else
               [sys.executable, str(Path(__file__).resolve().parent / "experiments" / "recorder_events.py")])
    rec = subprocess.Popen([*rec_cmd, "--ros-args",
                            "-p", f"bag_dir:={tmp}", "-p", f"name:={name}", "-p", f"compression:={args.compression}",
                            "-p", f"topics:=['{topics.JOINT_STATES}']",
                            *(["-p", f"queue_depth:={args.recorder_depth}"] if args.recorder_depth else [])],
                           env=rec_env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    results = []
    cpu_before = cpu_after = None
    try:
        time.sleep(1.0)  # the recorder's start-up CPU is not counted
        cpu_before = thread_cpu(rec.pid) if rec.poll() is None else None
        pub = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--publisher", "--rates", args.rates,
                              "--stage-s", str(stage_s), "--pause-s", str(args.pause_s), "--pub-depth", str(args.pub_depth)],
                             env=pub_env, capture_output=True, text=True, timeout=60 + len(rates) * (stage_s * 3 + args.pause_s))
        for line in pub.stdout.splitlines():
            if line.startswith("{"):
                results.append(json.loads(line))
        if not results or "error" in results[0]:
            print(f"publisher failed: {pub.stdout[-1000:]} {pub.stderr[-2000:]}")
            return 1
        time.sleep(1.0)
        cpu_after = thread_cpu(rec.pid) if rec.poll() is None else None
    finally:
        code = stop_process(rec, timeout=60)
    err = rec.stderr.read() if rec.stderr else ""
    from hybrid_sim.bag.reader import iter_messages

    counts: dict[int, int] = {}
    seqs: dict[int, set[int]] = {}
    dup = 0
    seen: set[tuple[int, int]] = set()
    import struct

    from hybrid_sim.bag.errors import BagReadError

    try:
        messages = list(iter_messages(tmp / name, topics=[topics.JOINT_STATES], decode=False))
    except BagReadError as exc:
        print(f"# BAG NOT FINISHED ({exc}); recorder exit {code}; its stderr ends: {err.strip()[-1500:]}")
        messages = list(iter_messages(tmp / name, topics=[topics.JOINT_STATES], decode=False, allow_truncated=True))
    for m in messages:
        sec, nsec = struct.unpack_from("<iI", m.data, 4)
        if (sec, nsec) in seen:
            dup += 1
        seen.add((sec, nsec))
        counts[sec] = counts.get(sec, 0) + 1
        seqs.setdefault(sec, set()).add(nsec)
    print(f"{'target/s':>9} {'published/s':>12} {'published':>10} {'recorded':>9} {'lost':>7}  verdict")
    best = 0  # highest lossless stage
    sustained = 0  # highest stage with no loss there and at every lower stage
    clean_so_far = True
    for r in results:
        got = counts.get(r["stage"], 0)
        lost = r["published"] - got
        ok = lost == 0
        if ok:
            best = max(best, r["achieved"])
        clean_so_far = clean_so_far and ok
        if clean_so_far:
            sustained = max(sustained, r["achieved"])
        print(f"{r['rate']:9d} {r['achieved']:12.0f} {r['published']:10d} {got:9d} {lost:7d}  {'no loss' if ok else 'LOSS'}"
              + ("" if ok else "  " + _gaps(seqs.get(r["stage"], set()), r["published"])))
    print(f"SUSTAINED without loss: {sustained:.0f} msg/s (no loss at it and every lower stage; target >= 20,000); "
          f"highest lossless stage {best:.0f} msg/s; recorder exit {code}, duplicates {dup}")
    recorded = sum(counts.values())
    stages_s = sum(r["published"] / r["achieved"] for r in results)
    if cpu_before is not None and cpu_after is not None and recorded:
        total = sum(v[0] for v in cpu_after.values()) - sum(v[0] for v in cpu_before.values())
        print(f"recorder CPU during the stages: {total:.2f} s = {total / recorded * 1e6:.1f} us per recorded message "
              f"({recorded} messages); by thread: CPU us/msg, voluntary / involuntary context switches per msg, "
              f"time runnable but waiting for a CPU (s, over {stages_s:.0f} s of stages):")
        for name, (cpu, vol, invol, wait) in sorted(cpu_after.items(), key=lambda kv: -kv[1][0]):
            b = cpu_before.get(name, [0.0, 0, 0, 0.0])
            if cpu - b[0] > 0 or vol - b[1] > 0:
                print(f"    {name:16s} {(cpu - b[0]) / recorded * 1e6:7.1f} us  {(vol - b[1]) / recorded:6.2f} / "
                      f"{(invol - b[2]) / recorded:5.2f}  waited {wait - b[3]:6.2f} s")
    pub_cpu = sum(r.get("cpu_s", 0.0) for r in results)
    if pub_cpu:
        print(f"publisher CPU: {pub_cpu / sum(r['published'] for r in results) * 1e6:.1f} us per published message "
              f"(by stage: {', '.join(format(r['cpu_s'] / r['published'] * 1e6, '.0f') for r in results)})")
    print(f"# load average at the end: {load_now()}")
    for line in err.splitlines():
        if "lost in the middleware" in line:
            print("# recorder: " + line.split("]: ", 1)[-1])
    if "not recorded" in err or "error" in err.lower():
        print("# recorder stderr: " + err.strip()[-500:])
    import shutil

    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
