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

"""Benchmarks: speed (``hppf bench speed``), accuracy (``hppf bench accuracy``) and reports.

* :mod:`.machine`: the facts of the machine a number was measured on;
* :mod:`.run`: the one track-and-score loop (HumanEva reader -> ``Tracker`` -> errors);
* :mod:`.training`: held-out action primitive models per (C, D), cached;
* :mod:`.speed`: per-configuration timing in a subprocess each (so peak memory is per
  configuration), with a baseline measured in the same run and the paper's 13 s/frame;
* :mod:`.accuracy`: the paper's experiments (motion model, particles, cameras, sequences)
  on synthetic sequences from shipped CMU clips, HPPF vs APF vs SIR at equal budgets;
* :mod:`.report`: Markdown tables laid out like the paper's and PNG plots (matplotlib Agg).

Nothing here is imported by the core; the benchmarks drive the same ``Tracker`` the node
and ``hppf track`` drive.
"""
