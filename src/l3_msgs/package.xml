<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>l3_msgs</name>
  <version>0.1.0</version>
  <description>Messages and services of the L3 transfer-learning workspace: batched domain
    state/action, cases and case-base services, action-mapping services, episode statistics,
    the agent's RunJob and the mapper's LearnMapping actions and the simulator lease. Every service response carries an l3_msgs/Status.</description>
  <maintainer email="l3@example.com">L3 maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
