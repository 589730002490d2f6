"""msg_defs/ and the RIHS01 table against the installed ROS, and rosbag2's concatenation rules."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import DefinitionNotFoundError
from hybrid_sim.bag.msgdefs import shipped_type_hash
from hybrid_sim.interface.topics import TOPIC_TYPES

REPO = Path(__file__).resolve().parents[2]
TYPES = sorted(set(TOPIC_TYPES.values()))


def test_one_shipped_file_per_recorded_type() -> None:
    shipped = sorted(p.name for p in (REPO / "msg_defs").glob("*.msg"))
    assert shipped == sorted(msgdefs.definition_file_name(t) for t in TYPES)


@pytest.mark.parametrize("type_name", TYPES)
def test_shipped_definition_equals_the_one_built_from_installed_msg_files(type_name: str) -> None:
    installed = msgdefs.installed_full_text(type_name)
    shipped = (REPO / "msg_defs" / msgdefs.definition_file_name(type_name)).read_bytes().decode()
    assert shipped == installed
    assert msgdefs.shipped_full_text(type_name) == installed


@pytest.mark.parametrize("type_name", TYPES)
def test_type_hash_table_equals_installed_type_description(type_name: str) -> None:
    assert shipped_type_hash(type_name) == msgdefs.installed_type_hash(type_name)
    assert shipped_type_hash(type_name).startswith("RIHS01_") and len(shipped_type_hash(type_name)) == 7 + 64


@pytest.mark.parametrize("type_name", TYPES)
def test_type_hash_recomputed_from_the_installed_description(type_name: str) -> None:
    """Independent of the .json's own hash list: rosidl's hashing of the type description."""
    from rosidl_generator_type_description import calculate_type_hash

    json_path = msgdefs.find_msg_file(type_name).with_suffix(".json")
    description = json.loads(json_path.read_text())["type_description_msg"]
    assert calculate_type_hash(description) == shipped_type_hash(type_name)


def test_generator_check_mode_reports_no_difference() -> None:
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "gen_msg_defs.py"), "--check"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_jointstate_layout_is_rosbag2s() -> None:
    text = msgdefs.shipped_full_text("sensor_msgs/msg/JointState")
    header = msgdefs.find_msg_file("std_msgs/msg/Header").read_text()
    time_msg = msgdefs.find_msg_file("builtin_interfaces/msg/Time").read_text()
    own = msgdefs.find_msg_file("sensor_msgs/msg/JointState").read_text()
    sep = "=" * 80
    assert text == f"{own}\n{sep}\nMSG: std_msgs/Header\n{header}\n{sep}\nMSG: builtin_interfaces/Time\n{time_msg}"
    assert "# This is a message that holds data to describe the state" in text  # comments kept


# --- the concatenation rules, on a synthetic package tree --------------------------------------


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / "share" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_dependencies_sorted_depth_first_each_once_relative_names_resolved(tmp_path: Path) -> None:
    prefix = _tree(tmp_path, {
        "a_msgs/msg/Top.msg": "# top comment\nb_msgs/Zed z  # trailing\nLocal[] locals\nb_msgs/Alpha[3] alpha\nuint8 C=1\nstring s\n",
        "a_msgs/msg/Local.msg": "b_msgs/Alpha a\n",
        "b_msgs/msg/Alpha.msg": "float64 x\n",
        "b_msgs/msg/Zed.msg": "#   b_msgs/NotADep words\nAlpha inner\n",
    })
    text = msgdefs.installed_full_text("a_msgs/msg/Top", prefixes=[prefix])
    sep = "=" * 80
    top = (prefix / "share/a_msgs/msg/Top.msg").read_text()
    # sorted set: a_msgs/Local < b_msgs/Alpha < b_msgs/Zed; Alpha is emitted once (under Local,
    # depth first) and not again under Zed; the commented type is not a dependency.
    assert text == (
        top
        + f"\n{sep}\nMSG: a_msgs/Local\nb_msgs/Alpha a\n"
        + f"\n{sep}\nMSG: b_msgs/Alpha\nfloat64 x\n"
        + f"\n{sep}\nMSG: b_msgs/Zed\n#   b_msgs/NotADep words\nAlpha inner\n"
    )


def test_parse_dependencies_skips_primitives_and_comments() -> None:
    deps = msgdefs.parse_msg_dependencies("# Header h\nstring[] names\nbyte OK=0\nfloat64[36] c\nPose p\n", "geometry_msgs")
    assert deps == ["geometry_msgs/Pose"]


def test_missing_definition_names_the_type_and_where_it_looked(tmp_path: Path) -> None:
    with pytest.raises(DefinitionNotFoundError, match=r"nope_msgs/msg/Gone.*looked in"):
        msgdefs.installed_full_text("nope_msgs/msg/Gone", prefixes=[tmp_path])
    with pytest.raises(ValueError, match="not a ROS message type name"):
        msgdefs.split_type_name("JointState")


def test_matches_rosbag2s_own_expectation_for_its_test_fixture(tmp_path: Path) -> None:
    """rosbag2_cpp's test_local_message_definition_source (can_find_msg_deps) expects exactly this
    text for rosbag2_test_msgdefs/ComplexMsg (``BasicMsg b``) with BasicMsg = ``float32 c``."""
    prefix = _tree(tmp_path, {
        "rosbag2_test_msgdefs/msg/ComplexMsg.msg": "rosbag2_test_msgdefs/BasicMsg b\n",
        "rosbag2_test_msgdefs/msg/BasicMsg.msg": "float32 c\n",
    })
    assert msgdefs.installed_full_text("rosbag2_test_msgdefs/ComplexMsg", prefixes=[prefix]) == (
        "rosbag2_test_msgdefs/BasicMsg b\n"
        "\n"
        "================================================================================\n"
        "MSG: rosbag2_test_msgdefs/BasicMsg\n"
        "float32 c\n"
    )


@pytest.mark.parametrize("type_name", TYPES)
def test_split_full_text_inverts_build_full_text(type_name: str) -> None:
    text = msgdefs.shipped_full_text(type_name)
    texts = msgdefs.split_full_text(text, type_name)
    assert next(iter(texts)) == type_name and len(texts) == text.count("\nMSG: ") + 1
    by_type = {msgdefs.split_type_name(name): body for name, body in texts.items()}
    assert msgdefs.build_full_text(type_name, lambda t: by_type[msgdefs.split_type_name(t)]) == text
