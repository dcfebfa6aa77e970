# The whole B2P2 system, declaratively: read by `ros2 run b2p2_control bringup` (this
# environment: ./b2p2 sim) and by b2p2_control/launch/b2p2.launch.py (a real Jazzy
# install), so both start the same processes with the same parameter files.
#
# Modes:  sim       the pybullet robot, drivers on its pseudo-terminals, autonomous climb
#         teleop    the same robot (simulated unless hardware), the joystick drives, the
#                   climber engaged by a button
#         hardware  drivers on the real serial ports and a real joystick, no simulator
# Hosts:  robot     the robot's computer;  operator  the joystick + teleop station
# ${...}  variables below, plus run_dir, bag_dir, log_dir, mode (given by the bringup)

modes: [sim, teleop, hardware]

variables:
  world: thesis_real          # stair or world of the simulator (a name, a YAML path, 10x0.20x0.25)
  steps: "10"                 # steps the mission expects (thesis_real: 10)
  rtf: "1.0"                  # simulator real-time factor, an upper bound: 1 = never faster than real
                              # time; 0 = as fast as the stack allows. Lockstep (below) holds simulated
                              # time while a node lags, so a loaded machine runs slower, not differently
  mission_timeout: "240.0"    # s of simulated time for the autonomous climb
  mission: up                 # climb the stair (up), go down it from its top landing (down: the
                              # world must start the robot there, a stair with start: top), or
                              # up_and_down (climb, turn around on the top landing, descend)
  sim_seed: "0"               # seed of the simulated sensors' noise
  gamepad: teleop_xbox        # teleop mapping: teleop_xbox or teleop_ps4

mode_defaults:
  sim: {use_sim_time: true}
  teleop: {use_sim_time: true}
  hardware: {use_sim_time: false}

# CPUs a process runs on (cpu_set below), by set and mode: indexes into the CPUs the bringup
# may use, negative from the last; a mode not listed runs anywhere. On the robot the control
# processes wake one another about a thousand times a second: on one CPU each wake-up is a
# context switch, across CPUs an interrupt to the other one (on a virtual machine, an exit to
# the hypervisor). The launch file does the same with `taskset -c`.
cpu_sets:
  control: {hardware: [-1]}   # the drivers, the servo, the climber and the recorder

processes:
  - name: b2p2_sim
    package: b2p2_sim
    executable: sim
    modes: [sim, teleop]
    parameters:
      world: ${world}
      run_dir: ${run_dir}/devices
      real_time_factor: ${rtf}
      seed: ${sim_seed}
      lockstep: true            # simulated time waits for the drivers, servo and climber (never runs ahead)
    ready_log: "serial device motor_elongation_joint"
    required: true

  - name: motor_driver
    cpu_set: control
    package: b2p2_control
    executable: motor_driver
    params_files: [b2p2_control/config/motor_driver.yaml]
    parameters:
      reply_timeout: 0.1        # the simulator answers from its physics loop: allow it 100 ms
      ports: ["${run_dir}/devices/motor_left_track_joint", "${run_dir}/devices/motor_right_track_joint",
              "${run_dir}/devices/motor_front_joint", "${run_dir}/devices/motor_elongation_joint"]
    modes: [sim, teleop]
    required: true

  - name: motor_driver_hw
    cpu_set: control
    node: motor_driver
    package: b2p2_control
    executable: motor_driver
    params_files: [b2p2_control/config/motor_driver.yaml]   # the udev names of the real boards
    modes: [hardware]
    required: true

  - name: sensor_board_driver
    cpu_set: control
    package: b2p2_control
    executable: sensor_board_driver
    params_files: [b2p2_control/config/sensor_board_driver.yaml]
    parameters: {port: "${run_dir}/devices/sensor_board"}
    modes: [sim, teleop]
    required: true

  - name: sensor_board_driver_hw
    cpu_set: control
    node: sensor_board_driver
    package: b2p2_control
    executable: sensor_board_driver
    params_files: [b2p2_control/config/sensor_board_driver.yaml]
    modes: [hardware]
    required: true

  - name: tension_servo
    cpu_set: control
    package: b2p2_control
    executable: tension_servo
    params_files: [b2p2_control/config/tension_servo.yaml]
    required: true

  - name: stair_climber
    cpu_set: control
    package: b2p2_control
    executable: stair_climber
    params_files: [b2p2_control/config/stair_climber.yaml]
    required: true

  - name: planner
    package: b2p2_planning
    executable: planner
    params_files: [b2p2_planning/config/planner.yaml]
    parameters: {use_sim_time: false}   # a service: answers requests, keeps no time of its own

  - name: joy_driver
    package: b2p2_control
    executable: joy_driver
    params_files: [b2p2_control/config/joy_driver.yaml]
    host: operator
    when: joystick
    parameters: {use_sim_time: false}   # joystick events are wall-clock stamped

  - name: teleop
    package: b2p2_control
    executable: teleop
    params_files: ["b2p2_control/config/${gamepad}.yaml"]
    host: operator
    parameters: {use_sim_time: false}   # the joystick's clock: its timeout is the operator's, in wall time

  - name: recorder
    cpu_set: control
    package: b2p2_control
    executable: recorder
    params_files: [b2p2_control/config/recorder.yaml]
    args: [--all, --output, "${bag_dir}"]

  - name: climb_mission
    package: b2p2_control
    executable: climb_mission
    modes: [sim]
    parameters: {steps: "${steps}", timeout: "${mission_timeout}", use_sim_time: false,   # times from ground truth
                 direction: "${mission}", result_file: "${run_dir}/mission.json"}
    until: true

finally:
  - name: analysis
    package: b2p2_control
    executable: bag
    modes: [sim, teleop]
    args: [analyze, "${bag_dir}", -o, "${run_dir}/analysis"]
