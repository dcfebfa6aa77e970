"""Sensor models of B2P2 (pure Python, no ROS).

- :mod:`b2p2_core.sensors.sharp`: SHARP infrared range finders, voltage <-> distance.
- :mod:`b2p2_core.sensors.inclinometer`: the chassis 2-axis and the front 1-axis
  inclinometers, raw counts <-> angles.
- :mod:`b2p2_core.sensors.range_filter`: per-sensor outlier rejection / filtering and
  the fused distance to the step.
- :mod:`b2p2_core.sensors.board`: a decoded sensor-board frame -> SI readings (the
  sensor_board_driver's core).
"""
