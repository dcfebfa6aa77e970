cmake_minimum_required(VERSION 3.8)
project(b2p2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActuatorCommand.msg"
  "msg/ClimberState.msg"
  "msg/FrontPartCommand.msg"
  "msg/GroundTruth.msg"
  "msg/MotorBoardStatus.msg"
  "msg/MotorCommand.msg"
  "msg/MotorStatus.msg"
  "msg/RecorderStatus.msg"
  "msg/RobotConfiguration.msg"
  "msg/SensorBoardStatus.msg"
  "msg/TensionEvent.msg"
  "msg/TensionState.msg"
  "msg/TopicStatistics.msg"
  "srv/EngageClimber.srv"
  "srv/PlanPath.srv"
  DEPENDENCIES std_msgs geometry_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
