<!-- The closed loop on a ROS 1 graph: dnnctl_sim_node (the simulator, poses as vicon_bridge
     publishes them, cmd_vel in, /clock) and dnnctl_node, in simulated time. Needs
     scripts/build-ros.sh and
       ROS_PACKAGE_PATH=$PWD/target/ros:$ROS_PACKAGE_PATH roslaunch ros/launch/sim.launch
     The flight ends after duration_s; the simulator node prints its MAE. -->
<launch>
  <arg name="model" default="$(dirname)/../../models/dnn0.json"/>
  <arg name="mode" default="online"/>
  <arg name="trajectory" default='{"trajectory": "circle", "radius_m": 1, "speed_m_s": 1}'/>
  <arg name="duration_s" default="120"/>
  <arg name="seed" default="1"/>
  <arg name="vehicle" default=""/>
  <arg name="result" default=""/>
  <param name="/use_sim_time" value="true"/>
  <node pkg="dnnctl_ros" type="dnnctl_sim_node" name="dnnctl_sim_node" output="screen" required="true">
    <param name="trajectory" type="str" value="$(arg trajectory)"/>
    <param name="vehicle" type="str" value="$(arg vehicle)"/>
    <param name="duration_s" type="double" value="$(arg duration_s)"/>
    <param name="seed" type="int" value="$(arg seed)"/>
    <param name="result" type="str" value="$(arg result)"/>
    <param name="start_time" type="double" value="1000"/>
  </node>
  <node pkg="dnnctl_ros" type="dnnctl_node" name="dnnctl_node" output="screen">
    <param name="model" type="str" value="$(arg model)"/>
    <param name="mode" type="str" value="$(arg mode)"/>
    <param name="vehicle" type="str" value="$(arg vehicle)"/>
    <param name="trajectory" type="str" value="$(arg trajectory)"/>
    <param name="pose_type" type="str" value="TransformStamped"/>
    <param name="start_time" type="double" value="1000"/>
  </node>
</launch>
