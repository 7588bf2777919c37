<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>l3_bringup</name>
  <version>0.1.0</version>
  <description>Composes the L3 nodes: experiments (in-process and through the graph), the l3 command line, reproduction commands, metrics and plots.</description>
  <maintainer email="l3@example.com">L3 maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>l3_msgs</exec_depend>
  <exec_depend>l3_common</exec_depend>
  <exec_depend>l3_sim</exec_depend>
  <exec_depend>l3_agent</exec_depend>
  <exec_depend>l3_casebase</exec_depend>
  <exec_depend>l3_mapper</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-jsonschema</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- ros2 launch l3_bringup l3.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- optional, for running on a Ray cluster (the ray option of l3 sweep, run, reproduce):
       rosdep installs it with L3_WITH_RAY=1 set (a REP 149 condition reads the environment;
       unset, the dependency is left out) -->
  <exec_depend condition="$L3_WITH_RAY == 1">python3-ray-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-gymnasium-pip</test_depend>
  <test_depend>python3-ray-pip</test_depend>
  <test_depend>python3-websockets-pip</test_depend>
  <test_depend>python3-protobuf</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
