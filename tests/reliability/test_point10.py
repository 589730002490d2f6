"""Smaller hostile inputs (issue 15, points 8 and 10): a huge joint name is cut before it reaches
errors, logs and diagnostics; export gives every topic its own CSV; demo input errors exit 2."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from hybrid_sim.analysis.export import export_csv
from hybrid_sim.bag.writer import BagWriter
from hybrid_sim.interface.messages import MAX_NAME_SHOWN, parse_torque_command
from hybrid_sim.model.errors import CommandError
from reliability_helpers import assert_clean_error, hybrid_sim


def test_a_huge_joint_name_is_cut_in_the_error_and_the_diagnostics() -> None:
    from hybrid_sim.model import Powertrain, load_params
    from hybrid_sim.sim.loop import LoopConfig, PowertrainLoop

    name = "q" * 1_000_000
    with pytest.raises(CommandError) as err:
        parse_torque_command([name], [1.0])
    assert len(str(err.value)) < 200 and "1000000 characters" in str(err.value)
    loop = PowertrainLoop(Powertrain(load_params()), LoopConfig(mode="lockstep"))
    outcome = loop.offer_command([name], [1.0], loop.stamp_ns)
    assert not outcome.accepted
    assert len(outcome.problem) < 250 and len(str(loop.diagnostics())) < 2000
    assert str(err.value).count("q") <= MAX_NAME_SHOWN + 5


def test_export_gives_colliding_topics_their_own_files(tmp_path: Path) -> None:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    bag = tmp_path / "bag"
    topics = ["/a/b", "/a__b", "/a/b/", "/c"]
    with BagWriter(bag) as writer:
        for k, topic in enumerate(topics):
            writer.add_topic(topic, "std_msgs/msg/String")
            for i in range(k + 1):  # a different row count per topic
                data = store.serialize_cdr(store.types["std_msgs/msg/String"](data=f"{topic} {i}"), "std_msgs/msg/String")
                writer.write_serialized(topic, bytes(data), 1_000 * (10 * k + i + 1))
    written = export_csv(bag, tmp_path / "csv")
    assert sorted(written) == sorted(topics)
    assert len({p.name for p in written.values()}) == 4
    assert written["/c"].name == "c.csv"
    for k, topic in enumerate(topics):
        with open(written[topic], newline="") as fh:
            rows = list(csv.reader(fh))[1:]
        assert [r[-1] for r in rows] == [f"{topic} {i}" for i in range(k + 1)], topic


@pytest.mark.parametrize("args, needle", [
    (["--name", "../../x"], "plain folder name"),
    (["--name", ".."], "plain folder name"),
    (["--out", ""], "--out must name a folder"),
    (["--cycle", "/dev/zero"], "not a regular file"),
    (["--vehicle", "no_such_vehicle"], "--vehicle"),
])
def test_demo_input_errors_exit_2_and_write_nothing(tmp_path: Path, args: list[str], needle: str) -> None:
    out = tmp_path / "out"
    argv = ["demo", "--out", str(out), *args] if "--out" not in args else ["demo", *args]
    proc = hybrid_sim(*argv, timeout_s=120)
    assert_clean_error(proc, "hybrid-sim demo: error:", needle, code=2)
    assert not (tmp_path / "x").exists() and not list(tmp_path.parent.glob("x"))
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.ros
def test_a_demo_that_fails_during_the_run_removes_its_empty_bag_folder(ros_isolated, tmp_path: Path) -> None:
    out = tmp_path / "out"
    # 1 s of wall time is too short for the graph to start: the run fails after the recorder made the folder
    proc = hybrid_sim("demo", "--cycle", "reverse", "--out", str(out), "--name", "short", "--timeout-s", "1",
                      timeout_s=120)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert "took longer than 1 s" in proc.stderr
    assert not (out / "short").exists(), sorted(p.name for p in (out / "short").iterdir())
    # measured: the recorder has created the folder (and its empty .mcap) by then, so it was removed
    assert "removed the empty bag folder" in proc.stderr or "recorder" not in (out / "short.logs" / "recorder.log").read_text()
    assert (out / "short.logs").is_dir()  # the logs stay, to tell why
