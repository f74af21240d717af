# Field layout of hri_msgs/msg/Skeleton2D from ros4hri/hri_msgs (Copyright PAL Robotics S.L.
# and the ROS4HRI contributors, BSD / Apache-2.0), reproduced so that the RIHS01 type hash
# matches the released package (unbounded array, as in the releases since 0.8.0).
# The 2-D skeleton of one body in one image; (0, 0) is the image's top-left corner.

# The stamp is the acquisition time of the source image.
std_msgs/Header header

# Keypoint indices, OpenPose COCO order.
uint8 NOSE = 0
uint8 NECK = 1
uint8 RIGHT_SHOULDER = 2
uint8 RIGHT_ELBOW = 3
uint8 RIGHT_WRIST = 4
uint8 LEFT_SHOULDER = 5
uint8 LEFT_ELBOW = 6
uint8 LEFT_WRIST = 7
uint8 RIGHT_HIP = 8
uint8 RIGHT_KNEE = 9
uint8 RIGHT_ANKLE = 10
uint8 LEFT_HIP = 11
uint8 LEFT_KNEE = 12
uint8 LEFT_ANKLE = 13
uint8 LEFT_EYE = 14
uint8 RIGHT_EYE = 15
uint8 LEFT_EAR = 16
uint8 RIGHT_EAR = 17

# The 18 keypoints, indexed by the constants above.
NormalizedPointOfInterest2D[] skeleton
