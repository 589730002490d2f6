"""Bounded resources for untrusted input: YAML alias bombs in every YAML the project reads, error
messages that never format an unbounded value, cycle files with size/row/speed limits named in the
error. Every hostile input is built here."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.metadata import read_metadata_yaml
from hybrid_sim.cycles import CycleError, load_cycle
from hybrid_sim.cycles import cycle as cycle_module
from hybrid_sim.model.errors import ParameterError
from hybrid_sim.model.params import load_params, vehicle_path
from hybrid_sim.safe_yaml import MAX_YAML_NODES, YamlError, bounded_repr, load_yaml
from reliability_helpers import assert_clean_error, hybrid_sim

LEVELS = 9  # 9 levels of 9 aliases: 9**9 = 387 million strings once expanded, from a few hundred bytes


def _bomb_anchors(indent: str = "") -> str:
    """YAML lines defining anchors l0..l8 (``l8`` expands to 9**9 strings) under a ``bomb`` key."""
    lines = [f'{indent}bomb:', f'{indent}  - &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, LEVELS):
        lines.append(f"{indent}  - &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_the_loader_refuses_an_alias_bomb_and_a_recursive_alias() -> None:
    text = _bomb_anchors()
    assert len(text) < 1000
    with pytest.raises(YamlError, match=f"more than {MAX_YAML_NODES} nodes"):
        load_yaml(text, "bomb.yaml")
    with pytest.raises(YamlError, match="recursive"):
        load_yaml("a: &x [1, *x]\n")
    assert load_yaml("base: &b {x: 1}\nother: *b\n") == {"base": {"x": 1}, "other": {"x": 1}}  # small aliases are fine


def test_yaml_numbers_have_no_digit_separators() -> None:
    assert load_yaml("a: 1_0\nb: 1:30\nc: 10\nd: 2.5e-3\ne: .inf\n") == {"a": "1_0", "b": "1:30", "c": 10, "d": 0.0025,
                                                                      "e": float("inf")}


@pytest.mark.parametrize("field", ["value", "name", "source", "unit"])
def test_a_vehicle_file_with_an_alias_bomb_is_one_short_error(tmp_path: Path, field: str) -> None:
    text = vehicle_path("prius_gen2").read_text(encoding="utf-8")
    raw = yaml.safe_load(text)
    assert "mass_kg" in raw["vehicle"]
    # put the bomb at the top, and refer to its deepest level from the chosen field
    body = _bomb_anchors()
    if field == "name":
        body += text.replace("name: prius_gen2", "name: *l8", 1)
    else:
        target = "{value: *l8, unit: kg, source: x}" if field == "value" else (
            "{value: 1360.0, unit: kg, source: *l8}" if field == "source" else "{value: 1360.0, unit: *l8, source: x}")
        lines = []
        for line in text.splitlines():
            if line.strip().startswith("mass_kg:"):
                line = line.split("mass_kg:")[0] + "mass_kg: " + target
            lines.append(line)
        body += "\n".join(lines)
    path = tmp_path / "bomb.yaml"
    path.write_text(body, encoding="utf-8")
    assert path.stat().st_size < 20_000
    with pytest.raises(ParameterError) as err:
        load_params(path)
    message = str(err.value)
    assert "alias bomb" in message and len(message) < 300 and "\n" not in message


def test_a_vehicle_value_of_unbounded_size_is_not_formatted(tmp_path: Path) -> None:
    raw = yaml.safe_load(vehicle_path("prius_gen2").read_text(encoding="utf-8"))
    raw["vehicle"]["mass_kg"]["value"] = "9" * 1_000_000
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    with pytest.raises(ParameterError, match="must be a finite number") as err:
        load_params(path)
    assert len(str(err.value)) < 400 and "1000000 characters" in str(err.value)


def test_unknown_top_level_sections_and_underscored_numbers_are_refused(tmp_path: Path) -> None:
    raw = yaml.safe_load(vehicle_path("prius_gen2").read_text(encoding="utf-8"))
    raw["engnie"] = {"inertia_kgm2": {"value": 0.2, "unit": "kg*m^2", "source": "typo"}}
    path = tmp_path / "typo.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    with pytest.raises(ParameterError, match="unknown section 'engnie'"):
        load_params(path)
    text = vehicle_path("prius_gen2").read_text(encoding="utf-8")
    lines = [ln.split("mass_kg:")[0] + "mass_kg: {value: 1_360, unit: kg, source: x}" if ln.strip().startswith("mass_kg:")
             else ln for ln in text.splitlines()]
    path.write_text("\n".join(lines), encoding="utf-8")
    with pytest.raises(ParameterError, match="'1_360' must be a finite number"):
        load_params(path)


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory) -> Path:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))
    from bag_samples import write_sample_bag

    return write_sample_bag(tmp_path_factory.mktemp("bags") / "small", 20)


def test_an_alias_bomb_in_metadata_custom_data_is_refused(small_bag: Path, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(small_bag, bag)
    text = (bag / "metadata.yaml").read_text()
    text = _bomb_anchors() + text.replace("  custom_data: {}", "  custom_data:\n    payload: *l8")
    assert "payload" in text
    (bag / "metadata.yaml").write_text(text)
    with pytest.raises(BagReadError, match="alias bomb"):
        read_metadata_yaml(bag)
    proc = hybrid_sim("bag", "info", str(bag), timeout_s=60)
    assert_clean_error(proc, "hybrid-sim bag info: error:", "alias bomb")


@pytest.mark.parametrize("shape", [
    "rosbag2_bagfile_information: hello",
    "[1, 2]",
    "CUSTOM[1, 2]",
    "FILES[1, 2]",
    "\xff\xfe",
])
def test_wrongly_shaped_metadata_is_one_line_for_info_and_repair(small_bag: Path, tmp_path: Path, shape: str) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(small_bag, bag)
    text = (bag / "metadata.yaml").read_text()
    if shape.startswith("CUSTOM"):
        data = text.replace("  custom_data: {}", "  custom_data: " + shape[6:]).encode()
        assert data != text.encode()
    elif shape.startswith("FILES"):
        data = text.replace("  relative_file_paths:\n    - small_0.mcap", "  relative_file_paths: " + shape[5:]).encode()
        assert data != text.encode()
    elif shape == "\xff\xfe":
        data = b"\xff\xfe" + text.encode()
    else:
        data = shape.encode()
    (bag / "metadata.yaml").write_bytes(data)
    info = hybrid_sim("bag", "info", str(bag), timeout_s=60)
    assert_clean_error(info, "hybrid-sim bag info: error:", "metadata")
    repair = hybrid_sim("bag", "repair", str(bag), timeout_s=60)
    both = repair.stdout + repair.stderr
    assert "Traceback" not in both
    assert repair.returncode == 0 and "metadata.yaml was unreadable" in repair.stdout, both  # rebuilt, old one kept
    assert (bag / "metadata.yaml.orig").read_bytes() == data
    assert read_metadata_yaml(bag).message_count == read_metadata_yaml(small_bag).message_count


def test_bounded_repr_is_bounded() -> None:
    assert len(bounded_repr("x" * 10**7)) < 130
    assert len(bounded_repr(list(range(10**6)))) < 60
    nested: list = []
    for _ in range(1000):
        nested = [nested]
    assert len(bounded_repr(nested)) < 30


# --- cycle files -----------------------------------------------------------------------------------

def test_cycle_from_a_device_or_fifo_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CycleError, match="not a regular file"):
        load_cycle("/dev/zero")
    fifo = tmp_path / "cycle.csv"
    os.mkfifo(fifo)
    with pytest.raises(CycleError, match="not a regular file"):
        load_cycle(fifo)  # would block forever on open() if it were read


def test_cycle_file_size_and_row_limits_are_named(tmp_path: Path, monkeypatch) -> None:
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:
        f.write(b"time_s,speed_mps\n")
        f.truncate(cycle_module.MAX_CYCLE_BYTES + 1)  # sparse: costs nothing to build
    with pytest.raises(CycleError, match=f"larger than {cycle_module.MAX_CYCLE_BYTES} bytes .*MAX_CYCLE_BYTES"):
        load_cycle(big)
    monkeypatch.setattr(cycle_module, "MAX_CYCLE_ROWS", 100)
    rows = tmp_path / "rows.csv"
    rows.write_text("time_s,speed_mps\n" + "".join(f"{k},1.0\n" for k in range(101)))
    with pytest.raises(CycleError, match="more than 100 samples .*MAX_CYCLE_ROWS"):
        load_cycle(rows)
    rows.write_text("time_s,speed_mps\n" + "".join(f"{k},1.0\n" for k in range(100)))
    assert load_cycle(rows).time_s.size == 100


@pytest.mark.parametrize("speed", ["500", "1e300", "-1e300"])
def test_implausible_cycle_speeds_are_refused(tmp_path: Path, speed: str) -> None:
    path = tmp_path / "fast.csv"
    path.write_text(f"time_s,speed_mps\n0,0\n1,{speed}\n2,0\n")
    with pytest.raises(CycleError, match="MAX_CYCLE_SPEED_MPS|negative speed"):
        load_cycle(path)


def test_cycle_csv_with_a_bom_loads_and_underscored_numbers_do_not(tmp_path: Path) -> None:
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufefftime_s,speed_mps\n0,0\n1,1.5\n".encode("utf-8"))
    assert load_cycle(path).speed_at(1.0) == 1.5
    path.write_text("time_s,speed_mps\n0,0\n1_0,1.5\n")
    with pytest.raises(CycleError, match="line 3: not a number"):
        load_cycle(path)
