<?xml version="1.0"?>
<!-- The ROS package face of icgvins-rs: with the repository on ROS_PACKAGE_PATH, `rosrun icgvins
     icgvins ros --config ...` and `roslaunch icgvins icgvins.launch config:=...` find the release
     binary (cargo build --release puts it in target/release). -->
<package format="2">
  <name>icgvins</name>
  <version>0.1.0</version>
  <description>INS-centric GNSS-visual-inertial navigation (IC-GVINS) in Rust</description>
  <maintainer email="icgvins-rs@users.noreply.github.com">icgvins-rs</maintainer>
  <license>GPL-3.0-or-later</license>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
</package>
