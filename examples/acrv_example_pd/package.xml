<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acrv_example_pd</name>
  <version>0.1.0</version>
  <description>A third party's attitude controller for the ACRV graph: a PD law on the quaternion error in the attitude controller's place, built in its own overlay workspace.</description>
  <maintainer email="gnc@acrv.dev">ACRV GNC team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>acrv_msgs</exec_depend>
  <exec_depend>acrv_gnc</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
