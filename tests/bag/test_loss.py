"""LossLedger: messages published but not recorded, from the publishers' sequence numbers."""

from __future__ import annotations

from pathlib import Path

from hybrid_sim.bag.loss import COMPLETE_KEY, MISSING_KEY, LossLedger, missing_messages
from hybrid_sim.bag.metadata import BagMetadata, write_metadata_yaml


def test_holes_leading_gap_and_restarts_are_counted() -> None:
    ledger = LossLedger()
    for seq in (1, 2, 3, 6, 7, 10):  # 4, 5, 8, 9 lost
        ledger.recorded("/a", seq)
    for seq in (5, 6, 7):  # 1-4 published before the first one recorded
        ledger.recorded("/b", seq)
    for seq in (1, 2, 3, 1, 2, 4):  # a restarted publisher: 3 lost in its second life
        ledger.recorded("/c", seq)
    for seq in range(1, 101):
        ledger.recorded("/d", seq)
    assert ledger.missing() == {"/a": 4, "/b": 4, "/c": 1}
    data = ledger.custom_data()
    assert data[COMPLETE_KEY] == "false" and data[MISSING_KEY] == "/a: 4, /b: 4, /c: 1"


def test_shared_topics_are_not_guessed_and_a_complete_run_says_so() -> None:
    ledger = LossLedger()
    for seq in (1, 5, 2, 6):  # two publishers interleaved
        ledger.recorded("/shared", seq)
    ledger.shared("/shared")
    ledger.recorded("/one", 1)
    ledger.recorded("/one", 2)
    assert ledger.missing() == {}
    assert ledger.custom_data()[COMPLETE_KEY] == "true"
    assert ledger.unverified() == ["/shared"]


def test_missing_messages_reads_back_what_the_recorder_wrote(tmp_path: Path) -> None:
    ledger = LossLedger()
    for seq in (1, 2, 5):
        ledger.recorded("/powertrain/fuel", seq)
    write_metadata_yaml(tmp_path, BagMetadata(relative_file_paths=["x.mcap"], custom_data=ledger.custom_data()))
    assert missing_messages(tmp_path) == {"/powertrain/fuel": 2}
    write_metadata_yaml(tmp_path, BagMetadata(relative_file_paths=["x.mcap"], custom_data={}))
    assert missing_messages(tmp_path) is None  # no accounting (another recorder)
    assert missing_messages(tmp_path / "nothing") is None
