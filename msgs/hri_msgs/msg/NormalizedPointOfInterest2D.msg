# Field layout of hri_msgs/msg/NormalizedPointOfInterest2D from ros4hri/hri_msgs (Copyright
# PAL Robotics S.L. and the ROS4HRI contributors, BSD / Apache-2.0).
# A point of interest in an image: x and y normalised to [0, 1] (origin at the top-left
# corner, x to the right, y down), c a confidence in [0, 1].
float32 x
float32 y
float32 c
