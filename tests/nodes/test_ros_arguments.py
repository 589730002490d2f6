"""ROS arguments rcl refuses (hybrid_sim.nodes.lifecycle.user_arguments): a parameter file with
YAML aliases, which rcl's parameter-file parser does not support for any ROS node, or a malformed
``-p``, ends every node executable with one line naming the problem and exit code 2, not a
traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ALIASED = """\
powertrain:
  ros__parameters: &shared
    vehicle: prius_gen2
controller:
  ros__parameters: *shared
"""


@pytest.mark.parametrize("executable", ["powertrain", "controller", "recorder", "composed"])
def test_a_parameter_file_with_yaml_aliases_is_a_one_line_error(find_executable, start_process, tmp_path: Path,
                                                                 executable: str) -> None:
    params = tmp_path / "aliased.yaml"
    params.write_text(ALIASED)
    proc = start_process([find_executable(executable), "--ros-args", "--params-file", str(params)], name=executable)
    assert proc.wait(timeout_s=60.0) == 2, proc.output()
    lines = proc.output().strip().splitlines()
    assert lines == [f"{executable}: error: bad ROS arguments: Couldn't parse params file: '--params-file {params}'. "
                     "Error: Will not support aliasing at line 5 (ROS parameter files take no YAML anchors or "
                     "aliases: write each value out)"], lines


def test_a_malformed_parameter_argument_is_a_one_line_error(find_executable, start_process) -> None:
    proc = start_process([find_executable("powertrain"), "--ros-args", "-p", "vehicle"], name="powertrain")
    assert proc.wait(timeout_s=60.0) == 2, proc.output()
    lines = proc.output().strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("powertrain: error: bad ROS arguments: "), lines
    assert "vehicle" in lines[0] and "Traceback" not in lines[0]
