"""Body model: parameter table, shape, batched forward kinematics, measurement points, fit.

The core of every layer above: particles are ``(P, 24)`` arrays laid out by
:mod:`hppf_ros.model.params`, turned into part frames and HumanEva joints by
:mod:`hppf_ros.model.kinematics`, sampled by :mod:`hppf_ros.model.points`, and obtained
from mocap by :mod:`hppf_ros.model.fit`.
"""
