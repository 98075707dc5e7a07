<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hfd_control</name>
  <version>0.1.0</version>
  <description>Proxy-based energy-optimal control allocation for an over-actuated hybrid feed drive
    (screw drive + linear motor), with a two-mass plant simulator, lock-step simulation and MCAP
    recording.</description>
  <maintainer email="hfd-control@example.org">hfd_control developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- cia402_driver: python-can (rosdep python3-can) and canopen (pip: canopen==2.4.1) -->
  <exec_depend>python3-can</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- bags: mcap, mcap-ros2-support (pip, pinned in requirements.txt; no rosdep keys);
       design tools: control (python-control, pip) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
