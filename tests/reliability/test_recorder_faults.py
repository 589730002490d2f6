"""Fault injection: the recorder killed or starved of disk while the lockstep graph runs
(powertrain + controller + recorder, the real nodes).

* SIGTERM -> a complete bag (footer, summary, metadata.yaml) with every period up to the signal;
* SIGKILL -> a bag readable up to its last complete chunk, losing at most the last chunk's worth of
  data (<= chunk_duration_s + the flush period of wall time); ``hybrid-sim bag repair`` completes it;
* disk full (a 256 kB tmpfs mounted in a private mount namespace) -> one clear error, the recorder
  and the run go on, and what was written before stays readable (repair completes it).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import time
from pathlib import Path

import pytest

from hybrid_sim.bag.reader import iter_messages, read_bag_info
from reliability_helpers import NS, PERIOD_NS, GraphProbe, hybrid_sim, ros_argv, ros_env, write_cycle

pytestmark = pytest.mark.ros

CHUNK_S = 0.5  # recorder chunk_duration_s (default) and discovery/flush period (default)


@pytest.fixture
def probe(rclpy_context):
    p = GraphProbe(rclpy_context)
    yield p
    p.close()


def _graph(start_process, tmp_path: Path, recorder_argv: list[str] | None = None):
    cycle = write_cycle(tmp_path / "cruise.csv", [(0.0, 0.0), (1.0, 0.0), (6.0, 8.0), (120.0, 8.0)])
    rec = start_process(recorder_argv or ros_argv("recorder", bag_dir=str(tmp_path / "bags"), name="run"),
                        name="recorder", env=ros_env())
    ctl = start_process(ros_argv("controller", cycle=str(cycle), progress_period_s=0.0, exit_when_done=False),
                        name="controller", env=ros_env())
    time.sleep(2.0)  # let the recorder match the controller's publishers before t = 0 (see RELIABILITY.md)
    pt = start_process(ros_argv("powertrain", mode="lockstep", lockstep_start_subscribers=3, lockstep_timeout_s=2.0),
                       name="powertrain", env=ros_env())
    return rec, ctl, pt


def _joint_stamps(path: Path, **kw) -> list[int]:
    return [m.publish_time_ns for m in iter_messages(path, topics=["/powertrain/joint_states"], decode=False, **kw)]


def _assert_contiguous(stamps: list[int]) -> None:
    assert stamps, "no joint_states in the bag"
    assert stamps[0] == 0, f"first recorded period at {stamps[0] / NS} s, not 0"
    gaps = [(a, b) for a, b in zip(stamps, stamps[1:]) if b - a != PERIOD_NS]
    assert not gaps, f"holes in the recorded periods: {gaps[:5]}"


def test_recorder_sigterm_gives_complete_bag(probe, start_process, tmp_path: Path) -> None:
    rec, ctl, pt = _graph(start_process, tmp_path)
    assert probe.spin_until(lambda: probe.last_stamp_ns >= 5 * NS or pt.returncode is not None, 60.0), pt.output()[-2000:]
    seen = probe.last_stamp_ns
    rec.signal_group(signal.SIGTERM)
    t0 = time.monotonic()
    assert rec.wait(15.0) == 0, rec.output()[-2000:]
    close_s = time.monotonic() - t0
    bag = tmp_path / "bags" / "run"
    info = read_bag_info(bag)
    assert info.complete, info.problem
    assert (bag / "metadata.yaml").is_file()
    stamps = _joint_stamps(bag)  # strict read: raises if anything is wrong
    _assert_contiguous(stamps)
    # what had reached the recorder is in the bag (it drains its queue at SIGTERM); the recorder
    # may lag the graph: up to 1.5 s of wall time, i.e. 1.5 s × the graph's real-time factor of sim
    # time (the lockstep graph runs several times real time; measured lags: 0.1 s wall on a quiet
    # machine, 0.54 s with two CPU hogs beside the graph)
    recent = [(st, w) for st, w, _ in probe.diags if w >= t0 - 1.5]
    speed = max(1.0, (recent[-1][0] - recent[0][0]) / NS / max(recent[-1][1] - recent[0][1], 1e-3)) if len(recent) > 1 else 1.0
    allowed_ns = int(max(1.0, 1.5 * speed) * NS)
    assert stamps[-1] >= seen - allowed_ns, (f"bag ends at {stamps[-1] / NS} s, the graph was at {seen / NS} s "
                                             f"({speed:.1f}x real time)")
    for topic in ("/powertrain/battery", "/powertrain/odometry", "/powertrain/fuel", "/powertrain/ledger"):
        assert abs(info.message_counts[topic] - len(stamps)) <= 2, (topic, info.message_counts[topic], len(stamps))
    assert pt.returncode is None and ctl.returncode is None  # the run goes on without its recorder
    print(f"recorder SIGTERM: complete bag, {info.message_count} messages, {len(stamps)} periods "
          f"(0..{stamps[-1] / NS:.2f} s, no hole; graph at {seen / NS:.2f} s), finished {close_s:.2f} s after the signal")


def test_recorder_sigkill_loses_at_most_the_last_chunk(probe, start_process, tmp_path: Path) -> None:
    rec, ctl, pt = _graph(start_process, tmp_path)
    assert probe.spin_until(lambda: probe.last_stamp_ns >= 5 * NS or pt.returncode is not None, 60.0), pt.output()[-2000:]
    probe.spin(0.3)
    kill_wall_ns = time.time_ns()
    seen_stamp = probe.last_stamp_ns
    rec.signal_group(signal.SIGKILL)
    rec.wait(10.0)
    bag = tmp_path / "bags" / "run"
    (mcap,) = bag.glob("*.mcap")
    size_killed = mcap.stat().st_size
    info = read_bag_info(bag)
    assert not info.complete
    tolerant = list(iter_messages(bag, decode=True, allow_truncated=True))  # readable, every message decodes
    stamps = [m.publish_time_ns for m in tolerant if m.topic == "/powertrain/joint_states"]
    _assert_contiguous(stamps)
    last_log_ns = max(m.log_time_ns for m in tolerant)
    lost_wall_s = (kill_wall_ns - last_log_ns) / NS
    lost_periods = (seen_stamp - stamps[-1]) // PERIOD_NS
    # at most the open chunk (<= CHUNK_S of wall time) + one flush period + scheduling slack
    assert lost_wall_s <= 2 * CHUNK_S + 0.5, f"{lost_wall_s:.2f} s of data lost"
    rep = hybrid_sim("bag", "repair", str(bag), timeout_s=120.0)
    assert rep.returncode == 0, rep.stderr
    repaired = list(iter_messages(bag, decode=False))  # strict now
    assert read_bag_info(bag).complete
    assert [(m.topic, m.log_time_ns, m.data) for m in repaired] == [(m.topic, m.log_time_ns, m.data) for m in tolerant]
    figures = json.loads(hybrid_sim("analyze", "--json", str(bag), timeout_s=120.0).stdout)
    # the analysis' duration spans the state topics' stamps; at a SIGKILL one topic's reader queue may
    # be behind the others (reliable delivery holds a topic's later samples until a gap is repaired)
    state_topics = ("/powertrain/joint_states", "/powertrain/odometry", "/powertrain/battery", "/powertrain/fuel")
    state_stamps = [m.publish_time_ns for m in tolerant if m.topic in state_topics]
    assert abs(figures["duration_s"] - (max(state_stamps) - min(state_stamps)) / NS) < 0.05
    print(f"recorder SIGKILL: {len(tolerant)} messages readable ({size_killed} bytes on disk), "
          f"{lost_periods} periods / {lost_wall_s:.2f} s wall lost at the tail; repair: {rep.stdout.splitlines()[0]}")
    assert pt.returncode is None and ctl.returncode is None


def test_recorder_disk_full(probe, start_process, tmp_path: Path) -> None:
    """The recorder writes into a 256 kB tmpfs (own mount namespace): ENOSPC after a few seconds."""
    if shutil.which("unshare") is None or os.geteuid() != 0:
        pytest.fail("disk-full injection needs `unshare -m` and root (mount a tmpfs)", pytrace=False)
    small = tmp_path / "small"
    small.mkdir()
    out = tmp_path / "out"
    # short chunks (0.1 s of data), so that several complete chunks fit the 256 kB whatever the
    # graph's speed: the bound on the bytes kept below then tests that only the open chunk is lost
    rec_argv = ros_argv("recorder", bag_dir=str(small), name="run", chunk_duration_s=0.1)
    script = ('mount -t tmpfs -o size=256k tmpfs "$0" || exit 97; "$@"; rc=$?; '
              f'cp -a "$0/run" "{out}" ; exit $rc')
    argv = ["unshare", "-m", "--propagation", "private", "sh", "-c", script, str(small), *rec_argv]
    rec, ctl, pt = _graph(start_process, tmp_path, recorder_argv=argv)
    assert probe.spin_until(lambda: "disk full" in rec.output() or rec.returncode is not None
                            or pt.returncode is not None, 90.0), rec.output()[-2000:]
    assert rec.returncode is None, f"recorder exited on disk full:\n{rec.output()[-2000:]}"
    full_at = probe.last_stamp_ns
    probe.spin(3.0)  # the run goes on
    assert rec.returncode is None and pt.returncode is None and ctl.returncode is None
    assert probe.last_stamp_ns > full_at + 2 * NS * 0.5, "the run stalled after the recorder's disk filled"
    log = rec.output()
    error_lines = [ln for ln in log.splitlines() if "disk full" in ln]
    assert len(error_lines) == 1, error_lines  # one clear error, not one per message
    assert "hybrid-sim bag repair" in error_lines[0]
    # stop the recorder itself (the shell then copies the bag out of the tmpfs)
    children = Path(f"/proc/{rec.proc.pid}/task/{rec.proc.pid}/children").read_text().split()
    assert len(children) == 1, children
    os.kill(int(children[0]), signal.SIGINT)
    rc = rec.wait(20.0)
    assert rc in (0, 1, 2), rec.output()[-2000:]  # exits, whatever the code, and the bag is copied out
    assert "Traceback" not in rec.output(), rec.output()[-3000:]
    (mcap,) = out.glob("*.mcap")
    size = mcap.stat().st_size
    # exact: the file ends where the writer's last complete write ended, and the write that failed
    # did not fit the 256 kB (so nothing written before it was lost, whatever the open chunk held)
    reported = re.search(r"\(a write of (\d+) bytes\); data up to offset (\d+) is intact", error_lines[0])
    assert reported, error_lines[0]
    failed_write, intact = int(reported[1]), int(reported[2])
    assert size == intact, (size, intact)
    assert intact + failed_write > 256 * 1024 >= size, (intact, failed_write)
    stamps = _joint_stamps(out, allow_truncated=True)
    _assert_contiguous(stamps)
    rep = hybrid_sim("bag", "repair", str(out), timeout_s=120.0)
    assert rep.returncode == 0, rep.stderr
    again = _joint_stamps(out)  # complete after repair, nothing written before the error lost
    assert again == stamps
    print(f"recorder disk full: error logged once, run went on ({(probe.last_stamp_ns - full_at) / NS:.1f} s sim after), "
          f"{size} bytes kept = {len(stamps)} periods (0..{stamps[-1] / NS:.2f} s, no hole), repaired; "
          f"exit code {rc}")


def test_recorder_file_size_limit(probe, start_process, tmp_path: Path) -> None:
    """The recorder under a 1 MB file-size limit (``prlimit --fsize``: EFBIG, Python ignores
    SIGXFSZ): one clear error, the recorder and the run go on, what was written stays readable.
    (The limit must exceed Fast DDS's 512 KiB shared-memory segment, which the SHM-only participant
    creates at start: at 200 kB the participant itself cannot be created.)"""
    if shutil.which("prlimit") is None:
        pytest.fail("needs prlimit (util-linux)", pytrace=False)
    limit = 1_000_000
    argv = ["prlimit", f"--fsize={limit}", *ros_argv("recorder", bag_dir=str(tmp_path / "bags"), name="run")]
    rec, ctl, pt = _graph(start_process, tmp_path, recorder_argv=argv)
    assert probe.spin_until(lambda: "File too large" in rec.output() or rec.returncode is not None
                            or pt.returncode is not None, 90.0), rec.output()[-2000:]
    assert rec.returncode is None, f"recorder exited at the size limit:\n{rec.output()[-2000:]}"
    at = probe.last_stamp_ns
    probe.spin(2.0)
    assert rec.returncode is None and pt.returncode is None and probe.last_stamp_ns > at + NS // 2
    errors = [ln for ln in rec.output().splitlines() if "File too large" in ln]
    assert len(errors) == 1, errors
    rc = rec.stop()
    log = rec.log_path.read_text(errors="replace")
    assert "Traceback" not in log, log[-3000:]
    bag = tmp_path / "bags" / "run"
    (mcap,) = bag.glob("*.mcap")
    size = mcap.stat().st_size
    assert size <= limit
    stamps = _joint_stamps(bag, allow_truncated=True)
    _assert_contiguous(stamps)
    rep = hybrid_sim("bag", "repair", str(bag), timeout_s=120.0)
    assert rep.returncode == 0, rep.stderr
    assert _joint_stamps(bag) == stamps
    print(f"recorder file-size limit: {errors[0].split('] ')[-1][:160]}; {size} bytes kept = "
          f"{len(stamps)} periods, repaired; exit code {rc}")
