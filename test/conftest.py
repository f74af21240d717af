"""Test-session set-up shared by every test.

Each pytest session talks DDS on a domain of its own and only on loopback, so parallel
runs (two developers, CI next to a session) never see each other's topics.
"""

import os
import random

os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
