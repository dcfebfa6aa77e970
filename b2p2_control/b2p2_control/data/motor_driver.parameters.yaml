# motor_driver's parameters, the one source of their defaults: `motor_driver --list-parameters` prints
# them; the shipped config/motor_driver.yaml is checked against this file by the suite.
# name: default, description (units), range [lo, hi] of a number (none: any value).

baud_rate:
  default: 115200
  description: baud rate
  range: [1200, 4000000]

rate:
  default: 100.0
  description: Hz, command/feedback cycle of each board
  range: [1.0, 500.0]

reply_timeout:
  default: 0.05
  description: s to wait for a board's reply
  range: [0.001, 5.0]

retries:
  default: 2
  description: re-sends after a timeout
  range: [0, 10]

board_watchdog_ms:
  default: 250
  description: board command watchdog (AT+WDT), 0 = off
  range: [0, 60000]

command_timeout:
  default: 0.3
  description: 's: older commands -> zero velocity / hold'
  range: [0.01, 60.0]

status_rate:
  default: 10.0
  description: Hz of motors/status
  range: [0.1, 100.0]

diagnostics_period:
  default: 1.0
  description: period of /diagnostics, s
  range: [0.01, 60.0]

feedback_timeout:
  default: 0.2
  description: 's: older feedback is left out of joint_states'
  range: [0.01, 10.0]

reconnect_period:
  default: 0.5
  description: s between attempts to open a missing port
  range: [0.05, 60.0]

check_identity:
  default: true
  description: refuse a board whose ATI name is not its joint

lost_after:
  default: 2
  description: cycles without a reply (after retries) before a board is declared lost
  range: [1, 1000]

realtime_priority:
  default: 15
  description: SCHED_FIFO priority of the board threads, 0 = do not ask (falls back to the normal policy if refused)
  range: [0, 99]
