# Copyright 2026 hppf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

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
