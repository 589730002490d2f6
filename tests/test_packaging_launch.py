"""launch/sim.launch.py: its arguments (read with ``ast``, without importing launch: it is not on
PyPI), what it starts (loaded with stand-in ``launch``/``launch_ros`` modules: only executables from
[project.scripts] and parameter files that exist), and the processes it starts with its defaults
recording a bag on sim time that starts at t = 0; the ROS parameter files are well-formed."""

from __future__ import annotations

import ast
import importlib.util
import sys
import tomllib
import types
from pathlib import Path

import pytest
import yaml

from hybrid_sim.nodes.launch_plan import ARGUMENT_DEFAULTS, NodePlan, graph_plan

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILE = REPO / "launch" / "sim.launch.py"
SCRIPTS = set(tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"])
DATA_FILES = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]
ARGUMENTS = ("vehicle", "cycle", "mode", "strategy", "use_sim_time", "record", "bag_dir", "params_file")


def ros_run_argv(plan: NodePlan, executable_path: str) -> list[str]:
    """The command line ``ros2 run`` would use for ``plan``'s node (``--params-file``, then ``-p``)."""
    args = [executable_path, "--ros-args"]
    if plan.params_file:
        args += ["--params-file", plan.params_file]
    for key, value in plan.parameters.items():
        text = ("true" if value else "false") if isinstance(value, bool) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


def declared_arguments() -> dict[str, dict[str, object]]:
    """name -> {"default": literal, "description": text (f-strings: their literal parts)} of every
    ``DeclareLaunchArgument(...)`` call in the launch file."""
    found: dict[str, dict[str, object]] = {}
    for call in ast.walk(ast.parse(LAUNCH_FILE.read_text())):
        if not (isinstance(call, ast.Call) and getattr(call.func, "id", None) == "DeclareLaunchArgument"):
            continue
        keywords = {k.arg: k.value for k in call.keywords}
        description = keywords.get("description")
        if isinstance(description, ast.JoinedStr):
            text = "".join(v.value for v in description.values if isinstance(v, ast.Constant))
        else:
            text = ast.literal_eval(description) if description is not None else ""
        found[ast.literal_eval(call.args[0])] = {
            "default": ast.literal_eval(keywords["default_value"]) if "default_value" in keywords else None,
            "description": text}
    return found


def test_launch_file_declares_every_argument_with_a_description() -> None:
    declared = declared_arguments()
    assert set(declared) == set(ARGUMENTS) == set(ARGUMENT_DEFAULTS)
    for name, arg in declared.items():
        assert len(str(arg["description"]).split()) >= 4, (name, arg)
        assert arg["default"] == ARGUMENT_DEFAULTS[name], (name, arg)  # the plan's defaults are the file's
    assert declared["use_sim_time"]["default"] == "true" and declared["record"]["default"] == "true"


class _Recorder:
    """Stand-in for a launch action/substitution: records its arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Recorder):
    def perform(self, context) -> str:
        return context.launch_configurations[self.args[0]]


def _stand_ins(share_dir: Path) -> dict[str, types.ModuleType]:
    mods = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.substitutions", "launch.event_handlers", "launch.events",
             "launch_ros", "launch_ros.actions", "ament_index_python", "ament_index_python.packages")}
    mods["launch"].LaunchDescription = type("LaunchDescription", (_Recorder,), {})
    for action in ("DeclareLaunchArgument", "OpaqueFunction", "LogInfo", "EmitEvent", "RegisterEventHandler"):
        setattr(mods["launch.actions"], action, type(action, (_Recorder,), {}))
    mods["launch.event_handlers"].OnProcessExit = type("OnProcessExit", (_Recorder,), {})
    mods["launch.events"].Shutdown = type("Shutdown", (_Recorder,), {})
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
    spec = importlib.util.spec_from_file_location("sim_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_launch_names_existing_executables_and_param_files(monkeypatch: pytest.MonkeyPatch, vehicle: str) -> None:
    module = _load_launch(monkeypatch, REPO)  # the repo's layout mirrors share/hybrid_sim for config/
    actions = module.generate_launch_description().args[0]
    declared = [a.args[0] for a in actions if type(a).__name__ == "DeclareLaunchArgument"]
    assert sorted(declared) == sorted(ARGUMENTS)
    opaque = next(a for a in actions if type(a).__name__ == "OpaqueFunction")
    context = types.SimpleNamespace(launch_configurations={**ARGUMENT_DEFAULTS, "vehicle": vehicle})
    started = opaque.kwargs["function"](context)
    nodes = [a for a in started if type(a).__name__ == "Node"]
    executables = [n.kwargs["executable"] for n in nodes]
    assert executables == ["powertrain", "controller", "recorder"]
    assert set(executables) <= SCRIPTS
    for node in nodes:
        assert node.kwargs["package"] == "hybrid_sim"
        *files, overrides = node.kwargs["parameters"]
        assert overrides["use_sim_time"] is True
        if node.kwargs["executable"] != "recorder":
            (params,) = files
            assert Path(params).is_file() and Path(params).name == f"{vehicle}.yaml", params
    shutdown = [a for a in started if type(a).__name__ == "RegisterEventHandler"]
    assert shutdown and shutdown[0].args[0].kwargs["target_action"] is nodes[1]  # the launch ends with the cycle
    no_bag = opaque.kwargs["function"](types.SimpleNamespace(
        launch_configurations={**ARGUMENT_DEFAULTS, "record": "false"}))
    assert [n.kwargs["executable"] for n in no_bag if type(n).__name__ == "Node"] == ["powertrain", "controller"]


@pytest.mark.ros
def test_launch_defaults_record_a_bag_on_sim_time_from_t0(ros_isolated, start_process, find_executable,
                                                          tmp_path: Path) -> None:
    """The launch file's processes with its defaults (a short cycle, the bag in tmp_path): the bag's
    log times are sim time (use_sim_time) and the first state is t = 0."""
    from hybrid_sim.bag.reader import iter_messages
    from hybrid_sim.bag.metadata import read_metadata_yaml
    from hybrid_sim.interface import topics as T

    plans = graph_plan({"cycle": "reverse", "bag_dir": str(tmp_path)}, REPO)
    procs = {p.name: start_process(ros_run_argv(p, find_executable(p.executable)), name=p.name) for p in plans}
    assert procs["controller"].wait(timeout_s=240) == 0, procs["controller"].output()[-3000:]
    from hybrid_sim.bag.watch import wait_until_quiet

    (bag,) = [p for p in tmp_path.iterdir() if p.is_dir() and p.name.startswith("rosbag2_")]
    wait_until_quiet(bag, quiet_s=1.0, limit_s=60.0)
    for name in ("recorder", "powertrain"):
        assert procs[name].stop() == 0, procs[name].output()[-3000:]
    meta = read_metadata_yaml(bag)
    assert meta.starting_time_ns < 1_000_000_000, meta.starting_time_ns  # sim time, not the wall clock
    states = list(iter_messages(bag, topics=[T.JOINT_STATES], decode=False))
    assert states[0].publish_time_ns == 0 and states[0].log_time_ns < 1_000_000_000
    # the whole 17 s cycle from t = 0 (its start handshake on the wall clock: with use_sim_time a
    # sim-time timer held the first answer until two lockstep timeouts had integrated held-command
    # periods) and the answer to its last command, no period on a held command
    assert states[-1].publish_time_ns == 17_010_000_000
    assert "cycle reverse starts at sim time 0.000 s" in procs["controller"].output()
    assert "integrating with the held command" not in procs["powertrain"].log_path.read_text()
    # log times on the recorder's sim clock (it follows /clock a little behind), not the wall clock
    assert abs(states[-1].log_time_ns - states[-1].publish_time_ns) < 1_000_000_000, states[-1].log_time_ns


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
