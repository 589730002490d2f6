"""The simulator's topic contract: names, message types and joint names, shared by every node,
the headless runner, the recorder and the analysis. Pure Python (no rclpy).

Types are written the way rosbag2 names them (``pkg/msg/Type``).
"""

from __future__ import annotations

# Members of the power-split gear set in the order of JointState.name on JOINT_STATES.
JOINT_NAMES: tuple[str, ...] = ("engine", "planet", "mg1", "mg2", "wheel")

# Names accepted in TORQUE_CMD's JointState.name. Efforts: engine, mg1, mg2 in N·m (signed, positive
# = motoring in the positive direction of rotation); brake = friction brake torque at the wheels,
# N·m, >= 0 (total of all wheels); mg1_lock = sun-gear lock request, 1.0 engaged / 0.0 released.
COMMAND_NAMES: tuple[str, ...] = ("engine", "mg1", "mg2", "brake", "mg1_lock")

JOINT_STATES = "/powertrain/joint_states"
BATTERY = "/powertrain/battery"
ODOMETRY = "/powertrain/odometry"
FUEL = "/powertrain/fuel"
# the ROS convention's aggregated topic (rqt_robot_monitor, diagnostic_aggregator), at diagnostics_rate_hz
DIAGNOSTICS = "/diagnostics"
DIAGNOSTICS_RATE_HZ = 1.0  # default /diagnostics rate, Hz of sim time (the powertrain's diagnostics_rate_hz)
# the energy ledger, numeric, at the state rate (JointState as a stamped named array: name = entry,
# position = energy J since reset)
LEDGER = "/powertrain/ledger"
TORQUE_CMD = "/powertrain/torque_cmd"
CLOCK = "/clock"
REGIME = "/controller/regime"
TARGET_SPEED = "/controller/target_speed"
DEMAND = "/controller/demand"
# what a run simulates, published once, latched (std_msgs/String of YAML): the vehicle parameter set
# (the powertrain's) and the controller settings (the controller's); a bag keeps them in custom_data
VEHICLE = "/powertrain/vehicle"
CONTROLLER_CONFIG = "/controller/config"

TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES: "sensor_msgs/msg/JointState",
    BATTERY: "sensor_msgs/msg/BatteryState",
    ODOMETRY: "nav_msgs/msg/Odometry",
    FUEL: "geometry_msgs/msg/Vector3Stamped",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    LEDGER: "sensor_msgs/msg/JointState",
    TORQUE_CMD: "sensor_msgs/msg/JointState",
    CLOCK: "rosgraph_msgs/msg/Clock",
    REGIME: "std_msgs/msg/String",
    TARGET_SPEED: "geometry_msgs/msg/TwistStamped",
    DEMAND: "geometry_msgs/msg/WrenchStamped",
    VEHICLE: "std_msgs/msg/String",
    CONTROLLER_CONFIG: "std_msgs/msg/String",
}

# the run's record: published once, before the first state (powertrain) or command (controller)
RECORD_TOPICS: tuple[str, ...] = (VEHICLE, CONTROLLER_CONFIG)
# transient-local topics: a subscriber that joins late gets the last value
LATCHED_TOPICS: frozenset[str] = frozenset({REGIME, *RECORD_TOPICS})

# The statuses (DiagnosticStatus.name) of /diagnostics that the analysis reads
LEDGER_STATUS, LOOP_STATUS, LIMITS_STATUS = "powertrain/ledger", "powertrain/loop", "powertrain/limits"

# Bags recorded before /diagnostics: the same DiagnosticArray at every state (the analysis reads it)
LEGACY_DIAGNOSTICS = "/powertrain/diagnostics"
LEGACY_TOPIC_TYPES: dict[str, str] = {LEGACY_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray"}
