"""hppf_ros: markerless multi-camera 3D body tracking with the Hierarchical Partitioned Particle Filter."""

__version__ = "0.1.0"
