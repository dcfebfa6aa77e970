# The simulator's parameters (b2p2_sim sim), the one source of their defaults: `sim --list-parameters`
# prints them; the shipped config/sim.yaml is checked against this file by the suite. devices.<name>
# (read-only: where each simulated serial device is) are declared when the devices open.
# name: default, description (units), range [lo, hi] of a number (none: any value).

world:
  default: thesis_real
  description: 'world: name in b2p2_sim/config/worlds, a YAML path or a stair spec'

physics_config:
  default: ''
  description: physics YAML (default b2p2_sim/config/physics.yaml)

mass_model:
  default: ''
  description: 'mass model of physics.yaml ('''' = its default: calibrated; ''thesis'')'

real_time_factor:
  default: 1.0
  description: simulated s per wall s; 0 = as fast as possible
  range: [0.0, 1000.0]

gui:
  default: false
  description: open the pybullet GUI

direct_io:
  default: false
  description: consume actuators/command and publish joint_states (no motor_driver)

serial_devices:
  default: true
  description: open ptys speaking the sensor-board and motor-board protocols

run_dir:
  default: /tmp/b2p2_sim
  description: directory of the device symlinks and devices.yaml

ground_truth_rate:
  default: 50.0
  description: Hz (sim time) of sim/ground_truth
  range: [1.0, 1000.0]

joint_states_rate:
  default: 100.0
  description: Hz (sim time) of joint_states with direct_io
  range: [1.0, 1000.0]

command_timeout:
  default: 0.5
  description: s (sim) without actuators/command -> tracks stop (direct_io); 0 = off
  range: [0.0, 60.0]

initial_theta:
  default: 0.0
  description: rad, front-part angle at start
  range: [-1.5, 1.5]

sensor_noise:
  default: true
  description: add the sensors' noise

seed:
  default: 0
  description: random seed of the sensor noise
  range: [0, 2147483647]

max_sim_time:
  default: 0.0
  description: s of simulated time after which the node exits; 0 = never
  range: [0.0, 1000000000.0]

diagnostics_period:
  default: 1.0
  description: s (wall clock) between /diagnostics messages
  range: [0.1, 60.0]

clock_rate:
  default: 100.0
  description: 'Hz (sim time) of /clock: the control stack''s finest period (the servo''s 100 Hz); each message wakes every node on sim time'
  range: [1.0, 1000.0]

lockstep:
  default: false
  description: 'hold simulated time while a participant of the control loop lags (see b2p2_core.sim.lockstep): the serial drivers, and the stamps of lockstep_topics'

lockstep_topics:
  default: [actuators/command, stair_climber/state]
  description: topics (header.stamp first) whose stamps report a participant's progress

lockstep_topic_lags:
  default: [0.04, 0.09]
  description: 's (sim) each lockstep_topics publisher may lag: its period + clock period + 2 physics steps, rounded up'

lockstep_device_lag:
  default: 0.04
  description: s (sim) a serial driver may lag (its 10 ms cycle, same rule)
  range: [0.0, 10.0]

lockstep_timeout:
  default: 5.0
  description: s (wall) without progress after which a participant holding the simulation is declared lost (killed or hung) and no longer waited for
  range: [0.1, 3600.0]
