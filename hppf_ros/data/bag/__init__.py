"""rosbag2 read and write for HumanEva-style multi-camera sequences.

``writer`` makes bags appear atomically (no partial bag on error or Ctrl-C), ``humaneva2bag``
converts a HumanEva sequence, ``reader`` turns any such bag (MCAP or sqlite3) back into
``FrameSet`` objects, ``topics`` holds the names and QoS both sides agree on and ``codec``
the one typestore and the message builder.
"""
