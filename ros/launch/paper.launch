<!-- The paper's setup: vicon_bridge's pose of the Bebop 2 in, bebop_autonomy's cmd_vel out,
     dnnctl_node stepping at 100 Hz on the wall clock. Needs scripts/build-ros.sh and
       ROS_PACKAGE_PATH=$PWD/target/ros:$ROS_PACKAGE_PATH roslaunch ros/launch/paper.launch
     (docs/controller.md, "On a ROS 1 graph"). -->
<launch>
  <arg name="model" default="$(dirname)/../../models/dnn0.json"/>
  <arg name="mode" default="online"/>
  <arg name="settings" default=""/>
  <arg name="trajectory" default='{"trajectory": "circle", "radius_m": 1, "speed_m_s": 1}'/>
  <arg name="pose_topic" default="/vicon/bebop/bebop"/>
  <arg name="command_topic" default="/bebop/cmd_vel"/>
  <arg name="pose_timeout_s" default="0.1"/>
  <arg name="save_on_shutdown" default="learned.json"/>
  <node pkg="dnnctl_ros" type="dnnctl_node" name="dnnctl_node" output="screen" required="true">
    <param name="model" type="str" value="$(arg model)"/>
    <param name="mode" type="str" value="$(arg mode)"/>
    <param name="settings" type="str" value="$(arg settings)"/>
    <param name="trajectory" type="str" value="$(arg trajectory)"/>
    <param name="pose_topic" type="str" value="$(arg pose_topic)"/>
    <param name="pose_type" type="str" value="TransformStamped"/>
    <param name="command_topic" type="str" value="$(arg command_topic)"/>
    <param name="pose_timeout_s" type="double" value="$(arg pose_timeout_s)"/>
    <param name="save_on_shutdown" type="str" value="$(arg save_on_shutdown)"/>
  </node>
</launch>
