<?xml version="1.0"?>
<!-- The ROS package face of icgvins-rs is this directory: with it on ROS_PACKAGE_PATH
     (export ROS_PACKAGE_PATH=$PWD/launch:$ROS_PACKAGE_PATH), rosrun runs ./icgvins, which starts
     the release binary in ../target/release, and roslaunch finds icgvins.launch. (Not the
     repository root: roslaunch walks the package directory following links, and the build tree
     links back to the repository.) -->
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
