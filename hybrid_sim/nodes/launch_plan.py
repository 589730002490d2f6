"""What ``launch/sim.launch.py`` starts, as plain data: the node processes and their parameters for
the launch arguments (strings; defaults :data:`ARGUMENT_DEFAULTS`, meanings: docs/ros.md, "The launch
file"). Free of ``launch`` (not on PyPI) and rclpy, so tests start exactly these processes without it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


PACKAGE = "hybrid_sim"
ARGUMENT_DEFAULTS: dict[str, str] = {
    "vehicle": "prius_gen2",
    "params_file": "",
    "cycle": "udds",
    "mode": "lockstep",
    "strategy": "",
    "use_sim_time": "true",
    "record": "true",
    "bag_dir": "",
}
_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


class LaunchArgumentError(ValueError):
    """A launch argument has a value the graph cannot use; the message names it."""


@dataclass(frozen=True)
class NodePlan:
    """One node process: the package's executable, its node name, its parameter file (or None)
    and the parameters set on top of it."""

    executable: str
    name: str
    params_file: str | None
    parameters: dict[str, Any] = field(default_factory=dict)


def default_bag_dir(environ: Mapping[str, str] | None = None) -> str:
    """``$ROS_HOME/hybrid_sim/bags`` (``ROS_HOME`` defaults to ``~/.ros``, where ROS keeps its
    logs), not the directory launch happened to be started in."""
    env = os.environ if environ is None else environ
    ros_home = env.get("ROS_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".ros")
    return os.path.join(ros_home, PACKAGE, "bags")


def _flag(args: Mapping[str, str], name: str) -> bool:
    text = str(args[name]).strip().lower()
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise LaunchArgumentError(f"launch argument {name}:={args[name]!r} must be true or false")


def graph_plan(arguments: Mapping[str, str], share_dir: str | Path) -> list[NodePlan]:
    """The node processes of the launch file for these arguments (missing ones take
    :data:`ARGUMENT_DEFAULTS`); ``share_dir``: the package's share directory (``config/`` in it)."""
    unknown = set(arguments) - set(ARGUMENT_DEFAULTS)
    if unknown:
        raise LaunchArgumentError(f"unknown launch argument(s): {', '.join(sorted(unknown))}")
    args = {**ARGUMENT_DEFAULTS, **{k: str(v) for k, v in arguments.items()}}
    mode = args["mode"].strip()
    if mode not in ("lockstep", "realtime"):
        raise LaunchArgumentError(f"launch argument mode:={mode!r} must be lockstep or realtime")
    vehicle = args["vehicle"].strip()
    params_file = args["params_file"].strip() or None
    if params_file is None:
        shipped = Path(share_dir) / "config" / f"{vehicle}.yaml"
        params_file = str(shipped) if shipped.is_file() else None
    sim_time = _flag(args, "use_sim_time")
    record = _flag(args, "record")
    recorders = 1 if record else 0
    powertrain = NodePlan("powertrain", "powertrain", params_file, {
        "vehicle": vehicle, "mode": mode, "use_sim_time": sim_time,
        "lockstep_start_subscribers": 1 + recorders, "lockstep_start_recorders": recorders})
    controller_parameters: dict[str, Any] = {"vehicle": vehicle, "cycle": args["cycle"].strip(),
                                             "use_sim_time": sim_time, "start_subscribers": recorders}
    if args["strategy"].strip():
        controller_parameters["strategy"] = args["strategy"].strip()
    nodes = [powertrain, NodePlan("controller", "controller", params_file, controller_parameters)]
    if record:
        nodes.append(NodePlan("recorder", "recorder", None, {
            "bag_dir": args["bag_dir"].strip() or default_bag_dir(), "use_sim_time": sim_time}))
    return nodes
