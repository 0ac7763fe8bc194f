# Fallback build of tf2_msgs/msg/TFMessage for machines where ROS 2 comes
# from PyPI wheels, which do not ship tf2_msgs. tools/build_interfaces.sh
# builds it only when `import tf2_msgs.msg` fails; a real Jazzy install
# has the package and this directory is never built (COLCON_IGNORE keeps
# colcon from picking it up). The definition is Jazzy's own, so the RIHS01
# type hash equals Jazzy's (test/test_robot_topics.py checks it).
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
