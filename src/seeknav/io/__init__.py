"""Log and map formats at the edge of seeknav: CARMEN, URG logs, ROS 2 bags, MCAP, PGM+YAML, TUM, g2o.

Each format lives in its own module (for example :mod:`seeknav.io.ros2bag`); import the one
you need. This package imports nothing heavy on its own.
"""
