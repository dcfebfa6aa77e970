# Parameters of b2p2_control/recorder (the topic selection, splitting and compression are
# command-line options, like `ros2 bag record`; see b2p2_control/doc/bags.md).
recorder:
  ros__parameters:
    use_sim_time: false        # true: log times from /clock (simulator, player --clock)
    discovery_interval: 0.25   # s, graph discovery period (new topics, new publishers' QoS)
    status_rate: 1.0           # Hz, recorder/status
