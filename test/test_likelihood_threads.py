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

"""The threaded likelihood kernels give the serial numbers, bit for bit, on any thread count."""

import numpy as np
import pytest
from likelihood_scene import SHAPE, render_scene, ring_cameras, true_pose

from hppf_ros.config import LikelihoodConfig
from hppf_ros.likelihood import BodyLikelihood, jit
from hppf_ros.model.shape import N_PARTS

pytestmark = pytest.mark.skipif(not jit.HAVE_NUMBA, reason="numba is not installed")


@pytest.fixture(scope="module")
def scene():
    return render_scene(true_pose(), ring_cameras(), seed=3)


def _likelihoods(scene, particles):
    L = BodyLikelihood(SHAPE, scene.cameras, LikelihoodConfig())
    L.set_observations(scene.observations)
    L.set_reference_colours(true_pose())
    return L.log_parts(particles, np.arange(N_PARTS)), L.log_global(particles)


def test_one_thread_and_two_threads_agree_bit_for_bit(scene):
    import numba

    rng = np.random.default_rng(5)
    n = 4 * jit.PARALLEL_MIN_PARTICLES    # threaded (and cut into chunks) at two threads
    particles = true_pose()[None] + rng.normal(0, 0.08, (n, 24)) * (np.arange(24) >= 3)
    assert jit.n_chunks(n, n) > 1 or numba.get_num_threads() < 2
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        assert jit.n_chunks(n, n) == 1
        parts_1, glob_1 = _likelihoods(scene, particles)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        parts_2, glob_2 = _likelihoods(scene, particles)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(parts_1, parts_2)
    np.testing.assert_array_equal(glob_1, glob_2)
    # a real spread of likelihoods, not all particles alike
    assert np.ptp(glob_1) > 0.1 and np.ptp(parts_1.sum(axis=1)) > 1.0


def test_small_calls_run_the_serial_build():
    assert jit.n_chunks(10_000, jit.PARALLEL_MIN_PARTICLES - 1) == 1
    threads = jit.numba.get_num_threads()
    expected = 1 if threads < 2 else min(7, threads * jit.CHUNKS_PER_THREAD)
    assert jit.n_chunks(7, jit.PARALLEL_MIN_PARTICLES) == expected
