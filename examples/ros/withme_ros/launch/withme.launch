<!-- withme's node on a camera: roslaunch withme_ros withme.launch scene:=FILE|NAME
     image:=camera/image_raw [preset:=NAME | config:=FILE] [out:=DIR] -->
<launch>
  <arg name="scene" default="hri2016"/>
  <arg name="preset" default=""/>
  <arg name="config" default=""/>
  <arg name="image" default="camera/image_raw"/>
  <arg name="phases" default="withme/phase"/>
  <arg name="fov" default="40.0"/>
  <arg name="out" default=""/>
  <node pkg="withme_ros" type="withme_node" name="withme" output="screen" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="preset" value="$(arg preset)"/>
    <param name="config" value="$(arg config)"/>
    <param name="image_topic" value="$(arg image)"/>
    <param name="phase_topic" value="$(arg phases)"/>
    <param name="fov" value="$(arg fov)"/>
    <param name="out" value="$(arg out)"/>
    <!-- scene targets that follow TF frames, looked up at each image's stamp:
    <rosparam param="tf_targets">{Robot: robot_head}</rosparam> -->
  </node>
</launch>
