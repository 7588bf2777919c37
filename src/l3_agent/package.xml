<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>l3_agent</name>
  <version>0.1.0</version>
  <description>CB-HARL learners (SARSA(lambda), Q-learning, Q(lambda), SARSA; HA and L3 heuristics) over CMAC tile coding, and the agent node that drives the simulator, case base and mapper.</description>
  <maintainer email="l3@example.com">L3 maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>l3_msgs</exec_depend>
  <exec_depend>l3_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
