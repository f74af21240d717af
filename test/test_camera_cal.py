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

"""HumanEva .cal files and the toolbox's interpretation of them (humaneva.md 2.1-2.3, 7.6 #1)."""

import logging

import cv2
import numpy as np
import pytest

from hppf_ros.camera import CalData, CalibrationError, Camera, read_cal, write_cal
from hppf_ros.camera.model import orthonormalise_rotation, rotation_matrix, rotation_vector

# humaneva.md 2.3: the S1 C1 pose with invented intrinsics, exactly as the official writer emits.
WORKED_CAL = (
    "765.000000 \n764.000000 \n327.500000 \n244.500000 \n0.000000 \n-0.250000 \n0.120000 \n"
    "0.001000 \n-0.000500 \n0.000000 \n-0.143362 \n0.989627 \n0.009217 \n0.167173 \n"
    "0.033395 \n-0.985362 \n-0.975449 \n-0.139723 \n-0.170226 \n-88.085447 \n804.781257 \n"
    "4315.339058 \n"
)
WORKED_OMC = np.array([1.2467411961, 1.4517111555, -1.2125599680])
# (world point mm, golden pixel) pairs of humaneva.md 2.3
WORKED_POINTS_MM = np.array([[0.0, 0.0, 1000.0], [300.0, -200.0, 1500.0], [0.0, 0.0, 0.0]])
WORKED_UV = np.array(
    [[312.9528189885, 211.2393383961], [264.5085584818, 118.8539676143],
     [312.0001613337, 385.8312021606]]
)


@pytest.fixture
def worked_path(tmp_path):
    p = tmp_path / "C1.cal"
    p.write_text(WORKED_CAL)
    return p


def test_worked_file_is_read_in_file_order(worked_path):
    cal = read_cal(worked_path)
    np.testing.assert_array_equal(cal.fc, [765.0, 764.0])
    np.testing.assert_array_equal(cal.cc, [327.5, 244.5])
    assert cal.alpha_c == 0.0
    np.testing.assert_array_equal(cal.kc, [-0.25, 0.12, 0.001, -0.0005, 0.0])
    np.testing.assert_array_equal(cal.R[0], [-0.143362, 0.989627, 0.009217])  # row-major
    np.testing.assert_array_equal(cal.R[:, 0], [-0.143362, 0.167173, -0.975449])
    np.testing.assert_array_equal(cal.T, [-88.085447, 804.781257, 4315.339058])
    assert str(worked_path) in cal.source


def test_writer_reproduces_the_official_format_byte_for_byte(worked_path, tmp_path):
    out = tmp_path / "copy.cal"
    write_cal(out, read_cal(worked_path))
    assert out.read_bytes() == WORKED_CAL.encode("ascii")
    assert not list(tmp_path.glob("*.tmp"))


def test_round_trip_keeps_the_22_numbers(tmp_path):
    rng = np.random.default_rng(7)
    # six-decimal numbers survive "%f" exactly; a real rotation and mm-sized T
    R = rotation_matrix(rng.normal(size=3))
    v = np.concatenate([[812.1, 809.9, 330.25, 240.75, 0.0012], rng.normal(0, 0.1, 5),
                        R.ravel(), rng.uniform(-5000, 5000, 3)])
    cal = CalData.from_vector(np.round(v, 6))
    p = tmp_path / "C2.cal"
    write_cal(p, cal)
    back = read_cal(p)
    assert back == cal
    np.testing.assert_array_equal(back.as_vector(), np.round(v, 6))
    # unrounded numbers come back to the writer's 6 decimals
    write_cal(p, CalData.from_vector(v))
    np.testing.assert_allclose(read_cal(p).as_vector(), v, rtol=0, atol=5.000001e-7)


def test_layout_crlf_and_extra_tokens(tmp_path, caplog):
    numbers = WORKED_CAL.split()
    p = tmp_path / "crlf.cal"
    p.write_bytes(("\r\n".join(" ".join(numbers[i:i + 5]) for i in range(0, 22, 5))).encode())
    assert read_cal(p) == read_cal_text(tmp_path, WORKED_CAL)
    p.write_text(WORKED_CAL + "1.0 junk\n")
    with caplog.at_level(logging.WARNING, logger="hppf_ros.camera.cal"):
        cal = read_cal(p)
    assert cal == read_cal_text(tmp_path, WORKED_CAL)
    assert "2 tokens after the 22" in caplog.text and "crlf.cal" in caplog.text


def read_cal_text(tmp_path, text):
    p = tmp_path / "ref.cal"
    p.write_text(text)
    return read_cal(p)


@pytest.mark.parametrize(
    "text, expected",
    [
        (" ".join(WORKED_CAL.split()[:21]), "found only 21 tokens"),
        ("", "found only 0 tokens"),
        (WORKED_CAL.replace("0.033395", "0.03x395"), "number 15 of 22 is not numeric: '0.03x395'"),
        (WORKED_CAL.replace("0.033395", "nan"), "number 15 of 22 is not finite"),
    ],
)
def test_bad_files_name_the_file_and_the_problem(tmp_path, text, expected):
    p = tmp_path / "bad.cal"
    p.write_text(text)
    with pytest.raises(CalibrationError) as err:
        read_cal(p)
    assert expected in str(err.value) and str(p) in str(err.value)


def test_binary_file_and_non_rotation_rejected(tmp_path):
    p = tmp_path / "bin.cal"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(CalibrationError, match="bin.cal: not a text"):
        read_cal(p)
    v = read_cal_text(tmp_path, WORKED_CAL).as_vector()
    v[10:13] *= -1  # flip a row: a reflection, det -1
    with pytest.raises(CalibrationError, match=r"flip\.cal: R is not a rotation.*det = -1"):
        Camera.from_cal(CalData.from_vector(v, source="flip.cal"), "C1", 656, 490)
    v[10:13] *= -2  # scaled row
    with pytest.raises(CalibrationError, match="R is not a rotation"):
        Camera.from_cal(CalData.from_vector(v), "C1", 656, 490)


def test_toolbox_orthonormalisation_of_the_worked_file(worked_path):
    cal = read_cal(worked_path)
    np.testing.assert_allclose(rotation_vector(cal.R), WORKED_OMC, rtol=0, atol=1e-9)
    cam = Camera.from_cal(worked_path, "C1", 656, 490)
    dev = np.max(np.abs(cam.R - cal.R))
    assert 3.5e-7 < dev < 3.7e-7  # humaneva.md 2.3: 3.6e-7
    np.testing.assert_allclose(cam.R.T @ cam.R, np.eye(3), rtol=0, atol=1e-15)
    np.testing.assert_allclose(cam.R, cv2.Rodrigues(WORKED_OMC)[0], rtol=0, atol=1e-9)


def test_golden_projections_of_the_worked_example(worked_path):
    cam = Camera.from_cal(worked_path, "C1", 656, 490)
    assert (cam.name, cam.width, cam.height) == ("C1", 656, 490)
    np.testing.assert_array_equal(cam.t, read_cal(worked_path).T / 1000.0)
    uv, valid = cam.project(WORKED_POINTS_MM / 1000.0)
    assert valid.all()
    np.testing.assert_allclose(uv, WORKED_UV, rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        cam.world_to_camera(WORKED_POINTS_MM[:2] / 1000.0) * 1000.0,
        [[-78.8683431, -180.5806391, 4145.1128003], [-315.1939319, -629.7887361, 3795.3095676]],
        rtol=0, atol=1e-6,
    )
    # the published camera centre (VideoPose3D), up to the file's 6-decimal rounding
    np.testing.assert_allclose(cam.centre * 1000.0, [4062.227, 663.2477, 1528.397], atol=0.01)
    # projecting with the file's R directly is 2e-5 px off: the orthonormalisation matters
    raw = Camera(name="raw", width=656, height=490, fx=765.0, fy=764.0, cx=327.5, cy=244.5,
                 skew=0.0, dist=cam.dist, R=read_cal(worked_path).R, t=cam.t)
    uv_raw, _ = raw.project(WORKED_POINTS_MM[:1] / 1000.0)
    np.testing.assert_allclose(uv_raw[0], [312.9528007454, 211.2393213433], rtol=0, atol=1e-6)


def test_camera_to_cal_round_trip(worked_path, tmp_path):
    cam = Camera.from_cal(worked_path, "C1", 656, 490)
    cal = cam.to_cal()
    np.testing.assert_allclose(cal.T, read_cal(worked_path).T, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(cal.R, cam.R)
    p = tmp_path / "again.cal"
    write_cal(p, cal)
    again = Camera.from_cal(p, "C1", 656, 490)
    uv0, _ = cam.project(WORKED_POINTS_MM / 1000.0)
    uv1, _ = again.project(WORKED_POINTS_MM / 1000.0)
    np.testing.assert_allclose(uv1, uv0, rtol=0, atol=1e-4)  # R re-rounded to 6 decimals


def test_rotation_vector_agrees_with_opencv_and_handles_pi():
    rng = np.random.default_rng(3)
    for om in rng.normal(size=(50, 3)):
        R = rotation_matrix(om)
        np.testing.assert_allclose(R, cv2.Rodrigues(om)[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(rotation_vector(R), cv2.Rodrigues(R)[0].ravel(), atol=1e-9)
    np.testing.assert_array_equal(rotation_vector(np.eye(3)), np.zeros(3))
    # theta = pi: the toolbox sign rule, and the axis with a zero x component it cannot sign
    for axis in ([2.0, -1.0, 0.5], [1.0, 1.0, -3.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]):
        w = np.asarray(axis) / np.linalg.norm(axis)
        R = 2.0 * np.outer(w, w) - np.eye(3)  # rotation by pi about w
        om = rotation_vector(R)
        assert abs(np.linalg.norm(om) - np.pi) < 1e-9
        np.testing.assert_allclose(rotation_matrix(om), R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(orthonormalise_rotation(R), R, rtol=0, atol=1e-12)
