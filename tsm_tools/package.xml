<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tsm_tools</name>
  <version>0.1.0</version>
  <description>Scenarios, offline simulator, launcher, recorder and bag analysis for the TSM stack.</description>
  <maintainer email="maintainers@tsm-control.org">TSM control stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>tsm_msgs_py</exec_depend>
  <exec_depend>tsm_model</exec_depend>
  <exec_depend>tsm_plant</exec_depend>
  <exec_depend>tsm_estimator</exec_depend>
  <exec_depend>tsm_controller</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- for the launch files (share/tsm_tools/launch), with a full ROS 2 install -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- rosbags and mcap come from PyPI (requirements.txt); rosdep has no keys for them. -->
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
