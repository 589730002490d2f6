"""hybrid_sim.nodes.parameters: the three nodes' parameter tables become typed descriptors with their
ranges, and a value of the wrong type is a ConfigError naming the parameter."""

from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterType

from hybrid_sim.nodes.parameters import ConfigError, Param, declare_parameters, descriptor

pytestmark = pytest.mark.ros


def test_descriptor_types_units_and_ranges() -> None:
    d = descriptor(Param("rate_hz", 1000, "integration rate", "Hz", True, (1, 1_000_000), "must divide 1e9"))
    assert (d.type, d.description, d.read_only, d.additional_constraints) == (
        ParameterType.PARAMETER_INTEGER, "integration rate [Hz]", True, "must divide 1e9")
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value, d.integer_range[0].step) == (1, 1_000_000, 1)
    d = descriptor(Param("soc_target", 0.6, "SOC target", range=(0.05, 0.95)))
    assert d.type == ParameterType.PARAMETER_DOUBLE and not d.integer_range and not d.read_only
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0.05, 0.95)
    assert descriptor(Param("topics", [""], "topics")).type == ParameterType.PARAMETER_STRING_ARRAY
    assert descriptor(Param("flag", True, "a flag", range=(0, 1))).integer_range == []  # a bool takes no range


def test_every_node_table_gives_descriptors_of_its_defaults_type() -> None:
    from hybrid_sim.nodes import controller_node, powertrain_node, recorder_node

    kinds = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
             float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
             list: ParameterType.PARAMETER_STRING_ARRAY}
    for module in (powertrain_node, controller_node, recorder_node):
        names = [p.name for p in module.PARAMETERS]
        assert len(names) == len(set(names)), module.__name__
        for p in module.PARAMETERS:
            assert descriptor(p).type == kinds[type(p.default)], p.name


def test_a_value_of_the_wrong_type_names_the_parameter(rclpy_context) -> None:
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    node = Node("parameters_test", context=rclpy_context,
                parameter_overrides=[Parameter("depth", Parameter.Type.STRING, "ten")])
    try:
        with pytest.raises(ConfigError, match="parameter depth: wrong type"):
            declare_parameters(node, (Param("depth", 10, "queue depth", range=(1, 100)),))
        assert declare_parameters(node, (Param("period_s", 0.5, "period", "s"),)) == {"period_s": 0.5}
    finally:
        node.destroy_node()


def test_the_powertrains_writable_parameters_take_effect_or_are_refused_whole(rclpy_context) -> None:
    from rclpy.parameter import Parameter

    from hybrid_sim.nodes.powertrain_node import PowertrainNode

    node = PowertrainNode(context=rclpy_context)
    try:
        results = node.set_parameters_atomically([Parameter("cmd_timeout_s", value=1.5),
                                                  Parameter("real_time_factor", value=4.0),
                                                  Parameter("reset_rewinds_time", value=True)])
        assert results.successful
        assert node.loop.config.cmd_timeout_s == 1.5 and node.real_time_factor == 4.0 and node.reset_rewinds_time
        refused = node.set_parameters_atomically([Parameter("initial_speed_mps", value=3.0),
                                                  Parameter("initial_soc", value=1.5)])
        assert not refused.successful
        assert node.loop.config.initial_speed_mps == 0.0 and node.loop.config.initial_soc == 0.6  # all or nothing
    finally:
        node.destroy_node()


def test_the_controllers_writable_parameters_take_effect_and_the_rest_are_refused(rclpy_context) -> None:
    from rclpy.parameter import Parameter

    from hybrid_sim.nodes.controller_node import ControllerNode

    node = ControllerNode(context=rclpy_context)
    try:
        assert node.exit_when_done and node.progress_period_s == 60.0
        results = node.set_parameters_atomically([Parameter("exit_when_done", value=False),
                                                  Parameter("progress_period_s", value=5.0)])
        assert results.successful
        assert not node.exit_when_done and node.progress_period_s == 5.0
        assert not node.set_parameters([Parameter("progress_period_s", value=-1.0)])[0].successful
        assert not node.set_parameters([Parameter("cycle", value="hwfet")])[0].successful  # read-only
        assert node.progress_period_s == 5.0 and node.cycle.name == "udds"
    finally:
        node.destroy_node()
