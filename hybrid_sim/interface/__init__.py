"""The seam between the core and the world, ROS-free: the topic contract (:mod:`.topics`), the values
of every message from a ``State`` and the controller's output plus command validation
(:mod:`.messages`), and the one CDR encoder of the fixed-shape topics (:mod:`.encoder`). Nodes,
headless runs and the bag writer all take their bytes from here."""
