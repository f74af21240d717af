<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hri_msgs</name>
  <version>0.0.0</version>
  <description>Minimal hri_msgs for the pip-only hppf_ros set-up: IdsList, Skeleton2D and
    NormalizedPointOfInterest2D with the field layout of ros4hri/hri_msgs (ROS4HRI, REP-155).
    Built by `make setup` only when no hri_msgs is importable; a real ROS install keeps its
    own.</description>
  <maintainer email="hppf_ros@example.org">hppf_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
