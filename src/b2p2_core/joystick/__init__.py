"""Linux joystick input for the joy driver (no ROS).

- :mod:`b2p2_core.joystick.events`: the kernel's event structs (joystick API ``js_event``
  and evdev ``input_event``) parsed from raw bytes.
- :mod:`b2p2_core.joystick.state`: joy-package semantics (deadzone with rescaling,
  sticky buttons, coalescing, autorepeat) on top of the events.
- :mod:`b2p2_core.joystick.device`: discovery by id or name, open/read with hot-plug.
"""
