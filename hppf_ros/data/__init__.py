"""Data layer: mocap clips, HumanEva reader, synthetic sequences, rosbag read and write."""
