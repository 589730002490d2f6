"""Fault injection: corrupt bags. ``hybrid-sim analyze``/``export``/``replay``/``bag repair`` on
truncated, empty, non-MCAP, wrong-profile and broken-folder bags give one clear error line and no
traceback; a bounded random mutation fuzz (byte flips, overwrites, insertions, deletions,
truncations) of a small bag never hangs or crashes the bag reader, ``read_bag_info`` or
``repair_bag``, which raise only ``BagError`` subclasses."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from reliability_helpers import (SHORT_CYCLE, assert_clean_error, bin_path, child_env, hybrid_sim, ros_env, run_all,
                                 write_cycle)

HERE = Path(__file__).resolve().parent
FUZZ_MUTANTS = 200
FUZZ_PER_CASE_TIMEOUT_S = 10.0


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory) -> Path:
    """A complete 1-s headless bag (~60 kB, 3 chunks, ~800 messages): its .mcap file."""
    d = tmp_path_factory.mktemp("small_bag")
    cycle = write_cycle(d / "short.csv", SHORT_CYCLE)
    proc = hybrid_sim("run", "--headless", "--quiet", "--cycle", str(cycle), "--window", "0", "1",
                      "--out", str(d / "bag"), timeout_s=120.0)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (mcap,) = (d / "bag").glob("*.mcap")
    return mcap


@pytest.fixture(scope="module")
def corrupt(small_bag: Path, tmp_path_factory) -> dict[str, Path]:
    """The corrupt inputs, each a file or folder of its own."""
    from mcap.writer import Writer

    d = tmp_path_factory.mktemp("corrupt")
    data = small_bag.read_bytes()
    out: dict[str, Path] = {}

    def file(label: str, content: bytes) -> Path:
        p = d / f"{label}.mcap"
        p.write_bytes(content)
        out[label] = p
        return p

    file("truncated_mid", data[: len(data) // 2])
    file("truncated_head", data[:100])
    file("magic_only", data[:8])
    file("empty", b"")
    file("text", b"this is not an MCAP file, just text\n" * 10)
    file("zeros", bytes(4096))
    with open(d / "wrong_profile.mcap", "wb") as f:
        w = Writer(f)
        w.start(profile="foxglove", library="test")
        schema = w.register_schema("Thing", "jsonschema", b"{}")
        channel = w.register_channel("/thing", "json", schema)
        w.add_message(channel, log_time=1, data=b"{}", publish_time=1)
        w.finish()
    out["wrong_profile"] = d / "wrong_profile.mcap"
    (d / "empty_dir").mkdir()
    out["empty_dir"] = d / "empty_dir"
    bad_meta = d / "bad_metadata"
    bad_meta.mkdir()
    (bad_meta / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    out["bad_metadata"] = bad_meta
    missing = d / "missing_file"
    missing.mkdir()
    meta_src = small_bag.parent / "metadata.yaml"
    (missing / "metadata.yaml").write_text(meta_src.read_text())  # lists a .mcap that is not there
    out["missing_file"] = missing
    out["nonexistent"] = d / "does_not_exist"
    return out


# label -> substring of the error line (analysis and export share the reader)
EXPECTED = {
    "truncated_mid": "truncated or corrupt MCAP",
    "truncated_head": "truncated or corrupt MCAP",
    "magic_only": "corrupt MCAP header",
    "empty": "empty file (0 bytes)",
    "text": "not an MCAP file (bad magic",
    "zeros": "not an MCAP file (bad magic",
    "wrong_profile": "MCAP profile 'foxglove' is not 'ros2'",
    "empty_dir": "neither metadata.yaml nor *.mcap",
    "bad_metadata": "not a rosbag2 metadata file",
    "missing_file": "listed file(s) missing",
    "nonexistent": "no such file or directory",
}


def test_analyze_and_export_reject_corrupt_bags(corrupt: dict[str, Path], tmp_path: Path) -> None:
    exe = bin_path("hybrid-sim")
    commands = {}
    for label, path in corrupt.items():
        commands[f"analyze_{label}"] = [*exe, "analyze", str(path)]
        commands[f"json_{label}"] = [*exe, "analyze", "--json", str(path)]
        commands[f"export_{label}"] = [*exe, "export", str(path), "--csv", str(tmp_path / f"csv_{label}")]
    results = run_all(commands, timeout_s=120.0)
    for label, needle in EXPECTED.items():
        for verb in ("analyze", "json", "export"):
            prog = "export" if verb == "export" else "analyze"
            line = assert_clean_error(results[f"{verb}_{label}"], f"hybrid-sim {prog}: error:", needle)
            assert results[f"{verb}_{label}"].stdout == "", f"{verb} {label}: output on stdout besides the error"
            assert len(line) < 400
        # nothing was exported from a bag that cannot be read
        assert not any((tmp_path / f"csv_{label}").glob("*.csv"))


def test_bag_repair_on_corrupt_inputs(corrupt: dict[str, Path], tmp_path: Path) -> None:
    """``hybrid-sim bag repair``: unrecoverable inputs (and a non-rosbag2 MCAP) get a one-line error
    and exit 2, writing nothing; a truncated bag is repaired and then analyses cleanly."""
    work = tmp_path / "work"
    work.mkdir()
    copies = {}
    for label in ("empty", "text", "zeros", "empty_dir", "nonexistent", "wrong_profile", "truncated_mid"):
        src = corrupt[label]
        dst = work / src.name
        if src.is_dir():
            shutil.copytree(src, dst)
        elif src.exists():
            shutil.copyfile(src, dst)
        copies[label] = dst
    exe = bin_path("hybrid-sim")
    results = run_all({k: [*exe, "bag", "repair", str(p)] for k, p in copies.items()}, timeout_s=120.0)
    assert_clean_error(results["empty"], "hybrid-sim bag repair: error:", "not an MCAP file", code=2)
    assert_clean_error(results["text"], "hybrid-sim bag repair: error:", "not an MCAP file", code=2)
    assert_clean_error(results["zeros"], "hybrid-sim bag repair: error:", "not an MCAP file", code=2)
    assert_clean_error(results["empty_dir"], "hybrid-sim bag repair: error:", "no .mcap file", code=2)
    assert_clean_error(results["nonexistent"], "hybrid-sim bag repair: error:", "no bag at", code=2)
    assert_clean_error(results["wrong_profile"], "hybrid-sim bag repair: error:", "is not 'ros2'", code=2)
    assert copies["wrong_profile"].read_bytes() == corrupt["wrong_profile"].read_bytes()  # left untouched
    assert not list(work.glob("wrong_profile.mcap.*"))  # no backup or temporary file either
    rep = results["truncated_mid"]
    assert rep.returncode == 0 and "Traceback" not in rep.stderr, rep.stderr
    assert "repaired:" in rep.stdout
    after = hybrid_sim("analyze", "--json", str(copies["truncated_mid"]), timeout_s=120.0)
    assert after.returncode == 0, after.stderr
    figures = json.loads(after.stdout)
    assert 0.3 < figures["duration_s"] <= 1.0  # the chunks before the cut survive


@pytest.mark.ros
def test_replay_rejects_corrupt_bags(ros_isolated, corrupt: dict[str, Path]) -> None:
    exe = bin_path("hybrid-sim")
    labels = ("truncated_mid", "empty", "text", "wrong_profile", "empty_dir", "nonexistent")
    results = run_all({k: [*exe, "replay", str(corrupt[k])] for k in labels}, timeout_s=120.0, env=ros_env())
    for label in labels:
        assert_clean_error(results[label], "hybrid-sim replay: error:", EXPECTED[label])
    bad_rate = hybrid_sim("replay", str(corrupt["text"]), "--rate", "0", env=ros_env())
    assert_clean_error(bad_rate, "--rate must be > 0")


def test_bag_package_survives_mutation_fuzz(small_bag: Path, tmp_path: Path) -> None:
    """200 mutants of the small bag through the bag reader (decoding every message; strict, and
    tolerating truncation), read_bag_info and (truncations) repair_bag: only BagError subclasses, no hang
    (10 s per stage), no interpreter crash. The analysis stage runs too; it must not hang or
    crash the interpreter (its exception class is asserted on the saved mutants of bug 1 in
    test_saved_fuzz_mutants_give_one_analysis_error; RELIABILITY.md)."""
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(HERE / "bag_fuzz_worker.py"), str(small_bag), str(tmp_path / "fuzz"), "20261213",
         str(FUZZ_MUTANTS), str(FUZZ_PER_CASE_TIMEOUT_S)],
        capture_output=True, text=True, timeout=240.0, stdin=subprocess.DEVNULL, env=child_env())
    wall = time.monotonic() - t0
    records = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert proc.returncode == 0, f"fuzz worker died (rc {proc.returncode}) after {len(records)} mutants:\n{proc.stderr[-3000:]}"
    assert len(records) == FUZZ_MUTANTS
    problems = []
    outcomes: dict[str, int] = {}
    for r in records:
        for stage, outcome in r["results"].items():
            outcomes[f"{stage}:{outcome.split(':')[0]}"] = outcomes.get(f"{stage}:{outcome.split(':')[0]}", 0) + 1
            if outcome == "HANG" or (stage != "analysis" and outcome.startswith("UNEXPECTED")):
                problems.append((r["i"], r["kind"], stage, outcome))
    print(f"bag fuzz: {len(records)} mutants in {wall:.1f} s; outcomes {json.dumps(outcomes, sort_keys=True)}")
    assert not problems, problems
    # the fuzz does reach the error paths and the good path
    assert outcomes.get("reader:ok", 0) > 20
    assert sum(v for k, v in outcomes.items() if k.startswith("reader:") and not k.endswith(":ok")) > 10
    assert max(r["wall_s"] for r in records) < 4 * FUZZ_PER_CASE_TIMEOUT_S


REPRO = Path(__file__).resolve().parent / "repro"


@pytest.mark.parametrize("mutant", sorted(p.name for p in REPRO.glob("*.mcap")))
def test_saved_fuzz_mutants_give_one_analysis_error(mutant: str, tmp_path: Path) -> None:
    """Byte-flip mutants that once crashed the analysis deep in numpy/struct/mcap_ros2 (AttributeError,
    MemoryError, struct.error, UnicodeDecodeError, ValueError) now raise AnalysisError naming the file."""
    from hybrid_sim.analysis import AnalysisError, analyze_bag
    from hybrid_sim.analysis.export import export_csv

    path = REPRO / mutant
    with pytest.raises(AnalysisError, match=re.escape(str(path))):
        analyze_bag(path)
    try:  # export decodes less than the analysis: it may succeed, but only AnalysisError may escape
        export_csv(path, tmp_path / "csv")
    except AnalysisError as exc:
        assert str(path) in str(exc)
