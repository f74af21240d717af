"""rosbag2 read and write for HumanEva-style multi-camera sequences.

``writer`` makes bags appear atomically (no partial bag on error or Ctrl-C), ``humaneva2bag``
converts a HumanEva sequence, ``reader`` turns any such bag (MCAP or sqlite3, directory or
bare file) back into ``FrameSet`` objects, ``topics`` holds the names, QoS and time base
both sides agree on, ``codec`` the one typestore and the message builder, ``errors`` the
``BagError`` type and ``progress`` the converter's stderr progress bar.
"""
