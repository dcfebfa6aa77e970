# joy_driver: the joy package's parameter names and defaults (joy_linux semantics).
joy_driver:
  ros__parameters:
    device_id: 0                # /dev/input/js0
    device_name: ""             # e.g. "Microsoft X-Box 360 pad" or "Sony Interactive Entertainment Wireless Controller"
    dev: ""                     # explicit path (wins over both)
    deadzone: 0.05
    autorepeat_rate: 20.0       # Hz; teleop treats Joy silence beyond joy_timeout as a lost joystick
    coalesce_interval_ms: 1
    sticky_buttons: false
    reconnect_period: 0.5
