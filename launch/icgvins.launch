<!-- roslaunch icgvins icgvins.launch config:=/path/to/config.yaml [out:=DIR] [mode:=gvins|vins|gins]
     Topics come from the config (imu_topic, gnss_topic, image_topic; IC-GVINS's /imu0, /gnss0, /cam0
     by default). Outputs: ~odometry, ~path, ~landmarks, /tf, and the files in `out`. -->
<launch>
  <arg name="config" default="$(find icgvins)/../config/robot.yaml"/>
  <arg name="out" default="$(env HOME)/icgvins_output"/>
  <arg name="mode" default="gvins"/>
  <node pkg="icgvins" type="icgvins" name="icgvins" output="screen" required="true"
        args="ros --config $(arg config) --out $(arg out) --mode $(arg mode)"/>
</launch>
