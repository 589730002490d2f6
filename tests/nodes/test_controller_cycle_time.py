"""The controller's cycle time starts at the first state it answers: started against a powertrain
that is already at t > 0 (after another controller's cycle, and after a ``~/reset`` that keeps sim
time running) it drives the whole cycle; ``reset_rewinds_time`` makes ``~/reset`` rewind sim time
to 0, and the reset's answer says which of the two it did."""

from __future__ import annotations

import re

import pytest

pytestmark = pytest.mark.ros

CYCLE = "reverse"  # 17.0 s
DONE = re.compile(r"cycle reverse done at t = ([0-9.]+) s after (\d+) commands")
STARTS = re.compile(r"cycle reverse starts at sim time ([0-9.]+) s")


def _call(node, executor, client, request, timeout_s: float = 30.0):
    assert client.wait_for_service(timeout_sec=timeout_s), client.srv_name
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=timeout_s)
    assert future.done(), client.srv_name
    return future.result()


def _drive_cycle(start_process, find_executable, label: str) -> tuple[float, float, int]:
    """One controller over the whole cycle: (sim time it started at, cycle time at the end, commands)."""
    controller = start_process([find_executable("controller"), "--ros-args", "-p", f"cycle:={CYCLE}",
                                "-p", "progress_period_s:=0.0"], name=label)
    assert controller.wait(timeout_s=180) == 0, controller.output()[-3000:]
    out = controller.output()
    started, done = STARTS.search(out), DONE.search(out)
    assert started and done, out[-3000:]
    return float(started.group(1)), float(done.group(1)), int(done.group(2))


def test_controller_drives_the_whole_cycle_when_started_late_or_after_a_reset(
        rclpy_context, start_process, find_executable) -> None:
    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    powertrain = start_process([find_executable("powertrain"), "--ros-args", "-p", "mode:=lockstep"])
    node = rclpy.create_node("cycle_time_test", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        t0, end, commands = _drive_cycle(start_process, find_executable, "first")
        assert t0 == 0.0 and end == pytest.approx(17.0) and commands >= 1700
        # started late: the powertrain waits at t = 17.01 s (or a lockstep timeout later) for the next one
        t0, end, commands = _drive_cycle(start_process, find_executable, "late")
        assert 17.0 < t0 < 20.0 and end == pytest.approx(17.0) and commands >= 1700

        reset = node.create_client(Trigger, "/powertrain/reset")
        answer = _call(node, executor, reset, Trigger.Request())
        assert answer.success and "sim time kept running" in answer.message, answer.message
        t0, end, commands = _drive_cycle(start_process, find_executable, "after_reset")
        assert t0 > 34.0 and end == pytest.approx(17.0) and commands >= 1700

        set_params = node.create_client(SetParameters, "/powertrain/set_parameters")
        flag = Parameter(name="reset_rewinds_time",
                         value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True))
        assert _call(node, executor, set_params, SetParameters.Request(parameters=[flag])).results[0].successful
        answer = _call(node, executor, reset, Trigger.Request())
        assert answer.success and "rewound to 0" in answer.message, answer.message
        t0, end, commands = _drive_cycle(start_process, find_executable, "after_rewind")
        assert t0 < 3.0 and end == pytest.approx(17.0) and commands >= 1700
    finally:
        executor.shutdown()
        node.destroy_node()
    assert powertrain.stop() == 0, powertrain.output()[-3000:]
