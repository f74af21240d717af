"""ROS 2 layer of hppf_ros: the only place that may import rclpy.

Modules here are thin: they convert messages, call the ROS-free core and publish. Pure-Python
helpers that the nodes need (such as the message synchroniser in ``sync``) also live here but
import no ROS module, so they can be unit-tested without a ROS installation.
"""
