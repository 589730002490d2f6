"""package.xml agrees with pyproject.toml and the topic contract; the parameter files name only
declared powertrain parameters with the declared types."""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from hybrid_sim.interface import topics

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
MANIFEST = ET.parse(REPO / "package.xml").getroot()


def _tags(tag: str) -> set[str]:
    return {(e.text or "").strip() for e in MANIFEST.findall(tag)}


def test_manifest_is_format_3_ament_python_with_the_project_metadata() -> None:
    assert MANIFEST.get("format") == "3"
    assert MANIFEST.findtext("name") == PYPROJECT["project"]["name"] == "hybrid_sim"
    assert MANIFEST.findtext("version") == PYPROJECT["project"]["version"]
    assert MANIFEST.findtext("export/build_type") == "ament_python"
    assert (REPO / "resource" / "hybrid_sim").is_file()
    assert "requires-python" not in PYPROJECT["project"]  # colcon-python-setup-py cannot parse it
    assert (REPO / "setup.py").read_text().split() == ["from", "setuptools", "import", "setup", "setup()"]


def test_exec_depends_cover_every_message_package_of_the_contract() -> None:
    deps = _tags("exec_depend")
    used = {t.split("/")[0] for t in topics.TOPIC_TYPES.values()}
    assert used <= deps, used - deps
    assert {"rclpy", "std_srvs", "python3-numpy", "python3-scipy", "python3-yaml", "python3-matplotlib"} <= deps
    assert "python3-pytest" in _tags("test_depend")


def test_ros_extra_pulls_a_wheel_for_every_message_package() -> None:
    extra = {r.split("[")[0].split(">")[0].strip() for r in PYPROJECT["project"]["optional-dependencies"]["ros"]}
    used = {t.split("/")[0] for t in topics.TOPIC_TYPES.values()} | {"rclpy", "std_srvs"}
    assert {"ros-jazzy-" + pkg.replace("_", "-") for pkg in used} <= extra


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_param_files_name_declared_powertrain_parameters_with_their_types(vehicle: str) -> None:
    from hybrid_sim.nodes.powertrain_node import PARAMETERS

    declared = {p.name: p.default for p in PARAMETERS}
    values = yaml.safe_load((REPO / "config" / f"{vehicle}.yaml").read_text())["/**"]["ros__parameters"]
    assert set(values) <= set(declared), set(values) - set(declared)
    for name, value in values.items():
        assert type(value) is type(declared[name]), (name, value)
    from hybrid_sim.model import load_params

    assert load_params(values["vehicle"]).name == vehicle
