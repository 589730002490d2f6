"""The simulation loop, ROS-free: :mod:`.loop` (``PowertrainLoop``: fixed-rate stepping, the command
gate, the safe state and the loop statistics) and :mod:`.headless` (a whole run of the controller and
the plant in one process, through that same loop: the lockstep graph without ROS)."""
