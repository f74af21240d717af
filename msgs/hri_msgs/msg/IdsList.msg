# Field layout of hri_msgs/msg/IdsList from ros4hri/hri_msgs (msg/IdsList.msg; Copyright
# PAL Robotics S.L. and the ROS4HRI contributors, BSD / Apache-2.0), reproduced so that the
# RIHS01 type hash matches the released package.
# The ROS4HRI ids (face, body, voice or person) currently tracked, e.g. on
# /humans/bodies/tracked; the header stamp ties the list to the frames it came from.
std_msgs/Header header
string[] ids
