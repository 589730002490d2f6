"""launch/sim.launch.py imports with stand-in `launch`/`launch_ros` modules (they are not on PyPI)
and names only executables from [project.scripts] and parameter files that exist; the ROS parameter
files are well-formed and carry the vehicle names the model ships."""

from __future__ import annotations

import importlib.util
import sys
import tomllib
import types
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = set(tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"])
DATA_FILES = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]


class _Recorder:
    """Stand-in for a launch action/substitution: records its arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Recorder):
    def perform(self, context) -> str:
        return context.launch_configurations[self.args[0]]


def _stand_ins(share_dir: Path) -> dict[str, types.ModuleType]:
    mods = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.substitutions", "launch_ros", "launch_ros.actions",
             "ament_index_python", "ament_index_python.packages")}
    mods["launch"].LaunchDescription = type("LaunchDescription", (_Recorder,), {})
    mods["launch.actions"].DeclareLaunchArgument = type("DeclareLaunchArgument", (_Recorder,), {})
    mods["launch.actions"].OpaqueFunction = type("OpaqueFunction", (_Recorder,), {})
    mods["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    mods["launch_ros.actions"].Node = type("Node", (_Recorder,), {})

    def get_package_share_directory(pkg: str) -> str:
        assert pkg == "hybrid_sim"
        return str(share_dir)

    mods["ament_index_python.packages"].get_package_share_directory = get_package_share_directory
    return mods


def _load_launch(monkeypatch: pytest.MonkeyPatch, share_dir: Path):
    for name, mod in _stand_ins(share_dir).items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location("sim_launch", REPO / "launch" / "sim.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_launch_names_existing_executables_and_param_files(monkeypatch: pytest.MonkeyPatch, vehicle: str) -> None:
    module = _load_launch(monkeypatch, REPO)  # the repo's layout mirrors share/hybrid_sim for config/
    description = module.generate_launch_description()
    actions = description.args[0]
    declared = [a for a in actions if type(a).__name__ == "DeclareLaunchArgument"]
    assert [a.args[0] for a in declared] == ["vehicle"]
    assert declared[0].kwargs["default_value"] == "prius_gen2"
    opaque = next(a for a in actions if type(a).__name__ == "OpaqueFunction")
    context = types.SimpleNamespace(launch_configurations={"vehicle": vehicle})
    nodes = opaque.kwargs["function"](context)
    executables = [n.kwargs["executable"] for n in nodes]
    assert executables == ["powertrain", "controller", "recorder"]
    assert set(executables) <= SCRIPTS
    for node in nodes:
        assert node.kwargs["package"] == "hybrid_sim"
        (params,) = node.kwargs["parameters"]
        assert Path(params).is_file(), params
        assert Path(params).name == f"{vehicle}.yaml"


def test_launch_and_config_files_are_installed_as_data_files() -> None:
    assert "launch/sim.launch.py" in DATA_FILES["share/hybrid_sim/launch"]
    for rel in DATA_FILES["share/hybrid_sim/config"]:
        assert (REPO / rel).is_file(), rel
    assert sorted(DATA_FILES["share/hybrid_sim/config"]) == sorted(
        str(p.relative_to(REPO)) for p in (REPO / "config").glob("*.yaml"))


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_param_file_is_a_ros_parameter_file_for_its_vehicle(vehicle: str) -> None:
    data = yaml.safe_load((REPO / "config" / f"{vehicle}.yaml").read_text())
    assert data["/**"]["ros__parameters"]["vehicle"] == vehicle
    for section in data.values():
        assert set(section) == {"ros__parameters"}
    powertrain = data["/**"]["ros__parameters"]
    assert powertrain["mode"] in ("realtime", "lockstep")
    assert powertrain["rate_hz"] % powertrain["publish_rate_hz"] == 0
