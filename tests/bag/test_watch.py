"""wait_until_quiet: returns once the bag's files stop growing, False while they keep growing."""

from __future__ import annotations

import threading
import time
from pathlib import Path

from hybrid_sim.bag.watch import bag_size_bytes, wait_until_quiet


def test_quiet_bag_returns_true_after_the_quiet_time(tmp_path: Path) -> None:
    (tmp_path / "run_0.mcap").write_bytes(b"x" * 100)
    (tmp_path / "metadata.yaml").write_text("ignored: not an mcap file\n")
    assert bag_size_bytes(tmp_path) == 100
    t0 = time.monotonic()
    assert wait_until_quiet(tmp_path, quiet_s=0.3, limit_s=5.0, poll_s=0.02)
    assert 0.3 <= time.monotonic() - t0 < 3.0


def test_growing_bag_waits_for_the_writer_then_gives_up_at_the_limit(tmp_path: Path) -> None:
    path = tmp_path / "run_0.mcap"
    path.write_bytes(b"")
    stop = threading.Event()

    def grow() -> None:
        while not stop.is_set():
            with path.open("ab") as f:
                f.write(b"y")
            time.sleep(0.02)

    writer = threading.Thread(target=grow)
    writer.start()
    try:
        t0 = time.monotonic()
        assert not wait_until_quiet(tmp_path, quiet_s=0.3, limit_s=1.0, poll_s=0.05)
        assert time.monotonic() - t0 >= 1.0
    finally:
        stop.set()
        writer.join()
    assert wait_until_quiet(tmp_path, quiet_s=0.2, limit_s=5.0, poll_s=0.02)  # the writer stopped


def test_missing_folder_counts_as_quiet_and_empty(tmp_path: Path) -> None:
    assert bag_size_bytes(tmp_path / "nope") == 0
    assert wait_until_quiet(tmp_path / "nope", quiet_s=0.1, limit_s=2.0, poll_s=0.02)
