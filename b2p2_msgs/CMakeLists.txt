cmake_minimum_required(VERSION 3.8)
project(b2p2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(diagnostic_msgs REQUIRED)

# Every msg/*.msg and srv/*.srv is an interface (adding a file is enough; re-run cmake).
file(GLOB _interfaces RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "msg/*.msg" "srv/*.srv")
list(SORT _interfaces)
rosidl_generate_interfaces(${PROJECT_NAME}
  ${_interfaces}
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs trajectory_msgs sensor_msgs diagnostic_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
