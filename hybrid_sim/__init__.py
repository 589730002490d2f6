"""hybrid_sim: a ROS 2 simulator of a power-split (Toyota Prius THS/HSD) hybrid powertrain.

The core subpackages (``model``, ``control``, ``cycles``, ``interface``, ``sim``, ``bag``, ``analysis``,
``optimal``, ``sweep``) and the top-level modules import without rclpy (tests/test_core_imports.py);
only ``hybrid_sim.nodes`` talks to ROS.
"""

__version__ = "0.1.0"
