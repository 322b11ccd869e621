<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spinner_lab</name>
  <version>0.1.0</version>
  <description>Bring-up of the capillary-spinner lab: the spinner-lab command, run orchestration, MCAP recorder and player, session analysis, shared helpers.</description>
  <maintainer email="lab-software@spinner-lab.org">Spinner lab software team</maintainer>
  <license>MIT</license>

  <exec_depend>spinner_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>spinner_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <exec_depend>python3-zstandard</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-psutil</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
