rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 23587500000
  starting_time:
    nanoseconds_since_epoch: 1341666667
  message_count: 24640
  topics_with_message_count:
  - topic_metadata:
      name: /imu/chassis
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 2365
  - topic_metadata:
      name: /imu/front
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 2365
  - topic_metadata:
      name: /ir/distance
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 473
  - topic_metadata:
      name: /ir/front_0
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 472
  - topic_metadata:
      name: /ir/front_1
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 472
  - topic_metadata:
      name: /ir/front_2
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 472
  - topic_metadata:
      name: /ir/front_3
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 472
  - topic_metadata:
      name: /ir/lateral_left
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 472
  - topic_metadata:
      name: /ir/lateral_right
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 472
  - topic_metadata:
      name: /joint_states
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 2364
  - topic_metadata:
      name: /sensor_board/status
      type: b2p2_msgs/msg/SensorBoardStatus
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_c9f2b3cb45ed1d67791a5376dac6c5426af4ac8527317fe13adfec326e344d73
    message_count: 22
  - topic_metadata:
      name: /sim/ground_truth
      type: b2p2_msgs/msg/GroundTruth
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_d7432944cfeb743fad3771eeef22b12aff0e5e7b9cd55ba83bb43d9d3bafff69
    message_count: 1179
  - topic_metadata:
      name: /sim/tension_events
      type: b2p2_msgs/msg/TensionEvent
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_924ef065fb47c671dd9dc528b7f8756ce5f807016d47204d37c48ae386e2eb10
    message_count: 0
  - topic_metadata:
      name: /actuators/command
      type: b2p2_msgs/msg/ActuatorCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_6a166dc920413d1137d5a57e1b0ff1f77beaf9b2e006e9191cdb1c63e214d89d
    message_count: 2371
  - topic_metadata:
      name: /front_part/state
      type: b2p2_msgs/msg/TensionState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_66416dd1718f231c6e8710a3bbebcf9fe04eef91843a5b5164b11d4c292e79b8
    message_count: 2368
  - topic_metadata:
      name: /cmd_vel
      type: geometry_msgs/msg/Twist
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a
    message_count: 4151
  - topic_metadata:
      name: /front_part/command
      type: b2p2_msgs/msg/FrontPartCommand
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_f1192b0311abbf3bfe987d20698ee531f4ff9d730ebeb29039ea72d9ecb6fe06
    message_count: 4150
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - last_step_relaxed_0.mcap
  files:
  - path: last_step_relaxed_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1341666667
    duration:
      nanoseconds: 23587500000
    message_count: 24640
  custom_data:
    b2p2.recorder.lost_messages: '{"/imu/chassis": 0, "/imu/front": 0, "/ir/distance":
      0, "/ir/front_0": 0, "/ir/front_1": 0, "/ir/front_2": 0, "/ir/front_3": 0, "/ir/lateral_left":
      0, "/ir/lateral_right": 0, "/joint_states": 0, "/sensor_board/status": 0, "/sim/ground_truth":
      0, "/sim/tension_events": 0, "/actuators/command": 0, "/front_part/state": 0,
      "/cmd_vel": 0, "/front_part/command": 0}'
    b2p2.recorder.statistics: '{"/imu/chassis": {"type": "sensor_msgs/msg/Imu", "received":
      2365, "written": 2365, "lost": 0, "before_match": 17, "sequence_unavailable":
      0}, "/imu/front": {"type": "sensor_msgs/msg/Imu", "received": 2365, "written":
      2365, "lost": 0, "before_match": 17, "sequence_unavailable": 0}, "/ir/distance":
      {"type": "sensor_msgs/msg/Range", "received": 473, "written": 473, "lost": 0,
      "before_match": 3, "sequence_unavailable": 0}, "/ir/front_0": {"type": "sensor_msgs/msg/Range",
      "received": 472, "written": 472, "lost": 0, "before_match": 4, "sequence_unavailable":
      0}, "/ir/front_1": {"type": "sensor_msgs/msg/Range", "received": 472, "written":
      472, "lost": 0, "before_match": 4, "sequence_unavailable": 0}, "/ir/front_2":
      {"type": "sensor_msgs/msg/Range", "received": 472, "written": 472, "lost": 0,
      "before_match": 4, "sequence_unavailable": 0}, "/ir/front_3": {"type": "sensor_msgs/msg/Range",
      "received": 472, "written": 472, "lost": 0, "before_match": 4, "sequence_unavailable":
      0}, "/ir/lateral_left": {"type": "sensor_msgs/msg/Range", "received": 472, "written":
      472, "lost": 0, "before_match": 4, "sequence_unavailable": 0}, "/ir/lateral_right":
      {"type": "sensor_msgs/msg/Range", "received": 472, "written": 472, "lost": 0,
      "before_match": 4, "sequence_unavailable": 0}, "/joint_states": {"type": "sensor_msgs/msg/JointState",
      "received": 2364, "written": 2364, "lost": 0, "before_match": 129, "sequence_unavailable":
      0}, "/sensor_board/status": {"type": "b2p2_msgs/msg/SensorBoardStatus", "received":
      22, "written": 22, "lost": 0, "before_match": 0, "sequence_unavailable": 0},
      "/sim/ground_truth": {"type": "b2p2_msgs/msg/GroundTruth", "received": 1179,
      "written": 1179, "lost": 0, "before_match": 68, "sequence_unavailable": 0},
      "/sim/tension_events": {"type": "b2p2_msgs/msg/TensionEvent", "received": 0,
      "written": 0, "lost": 0, "before_match": 0, "sequence_unavailable": 0}, "/actuators/command":
      {"type": "b2p2_msgs/msg/ActuatorCommand", "received": 2371, "written": 2371,
      "lost": 0, "before_match": 1, "sequence_unavailable": 0}, "/front_part/state":
      {"type": "b2p2_msgs/msg/TensionState", "received": 2368, "written": 2368, "lost":
      0, "before_match": 3, "sequence_unavailable": 0}, "/cmd_vel": {"type": "geometry_msgs/msg/Twist",
      "received": 4151, "written": 4151, "lost": 0, "before_match": 0, "sequence_unavailable":
      0}, "/front_part/command": {"type": "b2p2_msgs/msg/FrontPartCommand", "received":
      4150, "written": 4150, "lost": 0, "before_match": 0, "sequence_unavailable":
      0}}'
  ros_distro: jazzy
