# Field layout of tf2_msgs/msg/TFMessage from ros2/geometry2 (tf2_msgs/msg/TFMessage.msg,
# BSD-3-Clause, Copyright Open Source Robotics Foundation / Willow Garage), reproduced so that
# the RIHS01 type hash matches the released package: the list of transforms of one /tf or
# /tf_static message.
geometry_msgs/TransformStamped[] transforms
