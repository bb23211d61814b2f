<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cocpg_ros</name>
  <version>0.1.0</version>
  <description>
    Hip and knee reference trajectories for lower-limb exoskeletons from the
    cardioid-oscillator central pattern generator of Fu et al. 2024
    (Front. Neurobot. 18:1379906): a fixed-rate JointState generator node, tools to
    simulate, record and evaluate, and recorded human gait as rosbag2 MCAP bags.
  </description>
  <maintainer email="cocpg@example.org">cocpg developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Not in rosdep as far as we know; pip install rosbags mcap mcap-ros2-support (README). -->
  <!-- rosbags (bag reading/writing), mcap (the recorder's writer and bag-recover) -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
