# joy_driver's parameters, the one source of their defaults: `joy_driver --list-parameters` prints
# them; the shipped config/joy_driver.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

device_id:
  default: 0
  description: N of /dev/input/jsN
  range: [0, 255]

device_name:
  default: ''
  description: kernel joystick name to look for (wins over device_id)

dev:
  default: ''
  description: explicit device path (wins over device_name and device_id)

deadzone:
  default: 0.05
  description: axis dead zone, fraction of full travel (rescaled outside)
  range: [0.0, 0.99]

autorepeat_rate:
  default: 20.0
  description: 'Hz: re-publish the state without events (0 = off)'
  range: [0.0, 1000.0]

coalesce_interval_ms:
  default: 1
  description: 'ms: axis events within this interval share one message'
  range: [0, 1000]

sticky_buttons:
  default: false
  description: a press toggles the button, a release does nothing

reconnect_period:
  default: 0.5
  description: s between polls for a missing device
  range: [0.01, 60.0]

frame_id:
  default: joy
  description: header.frame_id of Joy

backend:
  default: js
  description: '''js'' (joystick API, /dev/input/jsN) or ''evdev'' (/dev/input/event*)'

evdev_axes:
  default: [0, 1, 2, 3, 4, 5, 16, 17]
  description: 'evdev stand-in without ioctls: ABS codes'

evdev_axis_min:
  default: [-32768, -32768, 0, -32768, -32768, 0, -1, -1]
  description: 'evdev stand-in: axis minima'

evdev_axis_max:
  default: [32767, 32767, 255, 32767, 32767, 255, 1, 1]
  description: 'evdev stand-in: axis maxima'

evdev_buttons:
  default: [304, 305, 307, 308, 310, 311, 314, 315, 316, 317, 318]
  description: 'evdev stand-in: key codes'
