# ROS 2 parameter file for the hybrid_sim graph with the Toyota Prius Gen 2 parameter set.
# Used by launch/sim.launch.py and `hybrid-sim demo --vehicle prius_gen2`:
#   ros2 run hybrid_sim powertrain --ros-args --params-file config/prius_gen2.yaml -p mode:=realtime
# Everything is under /** (every node of the graph reads what it declares): a later -p on the
# command line then overrides a value here (a node-name section would win over -p).
# The powertrain parameters are documented in docs/ros.md (units in the names).
/**:
  ros__parameters:
    vehicle: prius_gen2          # model parameter set: shipped name or path to a vehicle YAML file
    # powertrain node
    mode: lockstep             # realtime | lockstep
    rate_hz: 1000              # integration rate, Hz (nominal dt = 1/rate_hz)
    publish_rate_hz: 100       # state publication / control rate, Hz (divides rate_hz)
    real_time_factor: 1.0      # realtime mode: sim seconds per wall second
    cmd_timeout_s: 0.5         # sim seconds without a good command -> safe state (0 disables)
    lockstep_timeout_s: 2.0    # lockstep: wall seconds to wait for the answering command
    lockstep_start_subscribers: 2   # lockstep: joint_states subscribers (controller + recorder) before t = 0
    initial_speed_mps: 0.0
    initial_soc: 0.6
