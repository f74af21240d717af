"""Synthetic HumanEva-II sequences rendered from real CMU motion capture.

``writer.write_sequence(clip, root, SynthParams(...), rng)`` writes ``root/<subject>/`` in
the real HumanEva-II layout; ``cache.default_sequence()`` renders the default demo
sequence (cmu_07_01_walk, four 656x490 cameras, the whole 2.6 s clip) once and reuses it.
One module per concern: ``skeleton`` (clip -> positions and segment frames), ``body``
(capsules and ellipsoids on the CMU skeleton, per-subject shape and clothes), ``scene``
(the textured room), ``rig`` (camera placement that keeps the subject in view), ``render``
(ray casting with exact distortion, nearest hit, Lambert shading, sensor noise),
``markers`` (Plug-in-Gait markers that invert the toolbox's joint conversion).
"""
