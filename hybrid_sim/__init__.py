"""hybrid_sim: a ROS 2 simulator of a power-split (Toyota Prius THS/HSD) hybrid powertrain.

The core subpackages (``model``, ``control``, ``cycles``, ``bag``, ``analysis``) import without
rclpy; only ``hybrid_sim.nodes`` talks to ROS.
"""

__version__ = "0.1.0"
