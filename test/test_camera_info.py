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

"""CameraInfo fields <-> Camera, with binning and ROI, on dicts and real message objects."""

import math
import subprocess
import sys
from array import array

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import CameraInfo

from hppf_ros.camera import CalibrationError, Camera
from hppf_ros.camera.camera_info import camera_from_info, camera_info_fields


def skewed_camera():
    a = math.radians(40.0)
    return Camera.look_at(
        "C3", [4.0 * math.cos(a), 4.0 * math.sin(a), 1.5], [0.0, 0.0, 1.0], 656, 490,
        fx=765.0, fy=764.0, cx=327.5, cy=244.5, skew=0.003,
        dist=[-0.25, 0.12, 0.001, -0.0005, 0.02],
    )


def points(n, seed=0):
    return np.random.default_rng(seed).uniform([-0.8, -0.8, 0.2], [0.8, 0.8, 1.8], (n, 3))


def test_fields_are_the_camerainfo_fields():
    cam = skewed_camera()
    f = camera_info_fields(cam)
    assert set(f) == {
        "height", "width", "distortion_model", "d", "k", "r", "p", "binning_x", "binning_y", "roi"
    }
    assert (f["width"], f["height"], f["distortion_model"]) == (656, 490, "plumb_bob")
    assert f["d"] == [-0.25, 0.12, 0.001, -0.0005, 0.02]
    assert f["k"] == [765.0, 0.003 * 765.0, 327.5, 0.0, 764.0, 244.5, 0.0, 0.0, 1.0]
    assert f["r"] == [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    assert f["p"] == [765.0, 0.003 * 765.0, 327.5, 0.0, 0.0, 764.0, 244.5, 0.0, 0, 0, 1.0, 0]
    assert (f["binning_x"], f["binning_y"]) == (0, 0)
    assert f["roi"] == {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0,
                        "do_rectify": False}
    # every value is a plain Python type, so it can go into any message or YAML
    assert all(type(x) is float for x in f["d"] + f["k"] + f["r"] + f["p"])


def fill(msg, fields):
    for key, value in fields.items():
        if key == "roi":
            for rk, rv in value.items():
                setattr(msg.roi, rk, rv)
        else:
            setattr(msg, key, value)
    return msg


def rosbags_info(fields):
    ts = get_typestore(Stores.LATEST)
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    Roi, Info = ts.types["sensor_msgs/msg/RegionOfInterest"], ts.types["sensor_msgs/msg/CameraInfo"]
    return Info(
        header=Header(stamp=Time(sec=0, nanosec=0), frame_id="C3_optical_frame"),
        height=fields["height"], width=fields["width"],
        distortion_model=fields["distortion_model"],
        d=np.array(fields["d"]), k=np.array(fields["k"]), r=np.array(fields["r"]),
        p=np.array(fields["p"]), binning_x=fields["binning_x"], binning_y=fields["binning_y"],
        roi=Roi(**fields["roi"]),
    )


@pytest.mark.parametrize("kind", ["dict", "rclpy", "rosbags"])
def test_round_trip_through_dicts_and_messages(kind):
    cam = skewed_camera()
    f = camera_info_fields(cam)
    info = {"dict": lambda: f, "rclpy": lambda: fill(CameraInfo(), f),
            "rosbags": lambda: rosbags_info(f)}[kind]()
    if kind == "rclpy":
        assert isinstance(info.d, array)  # the awkward array('d') type really is exercised
    back = camera_from_info(info, "C3", cam.R, cam.t)
    assert back == cam
    X = points(200)
    np.testing.assert_array_equal(back.project(X)[0], cam.project(X)[0])


def render_blobs(camera_full, X, sigma=3.0):
    """Full-resolution image with one Gaussian blob per world point at its projected pixel."""
    uv, valid = camera_full.project(X)
    assert valid.all()
    jj, ii = np.meshgrid(np.arange(camera_full.width), np.arange(camera_full.height))
    img = np.zeros((camera_full.height, camera_full.width))
    for u, v in uv:
        img += np.exp(-((jj - u) ** 2 + (ii - v) ** 2) / (2 * sigma**2))
    return img, uv


def centroid(img):
    jj, ii = np.meshgrid(np.arange(img.shape[1]), np.arange(img.shape[0]))
    return np.array([(img * jj).sum(), (img * ii).sum()]) / img.sum()


@pytest.mark.parametrize("bx, by, roi", [(2, 2, None), (1, 1, (96, 64, 400, 320)),
                                         (2, 3, (60, 40, 520, 421))])
def test_binning_and_roi_match_the_full_resolution_image(bx, by, roi):
    """Crop and bin a rendered image; each blob's centroid must be where the camera says."""
    cam = skewed_camera()
    X = np.array([[0.0, 0.0, 1.0], [0.5, -0.3, 1.5], [-0.4, 0.5, 0.5]])  # blobs >= 90 px apart
    img, uv_full = render_blobs(cam, X)
    f = camera_info_fields(cam)
    f["binning_x"], f["binning_y"] = bx, by
    x0, y0, w, h = roi if roi else (0, 0, cam.width, cam.height)
    if roi:
        f["roi"] = {"x_offset": x0, "y_offset": y0, "width": w, "height": h, "do_rectify": False}
    small = camera_from_info(f, "C3", cam.R, cam.t)
    crop = img[y0:y0 + h, x0:x0 + w]
    hb, wb = h // by, w // bx
    binned = crop[:hb * by, :wb * bx].reshape(hb, by, wb, bx).mean(axis=(1, 3))
    assert (small.height, small.width) == binned.shape
    uv_small, valid = small.project(X)
    assert valid.all()
    for (u, v), uvf in zip(uv_small, uv_full, strict=True):
        rx, ry = 30 // bx, 30 // by  # +-30 full-res px = 10 sigma holds each blob
        j0, i0 = int(round(u)) - rx, int(round(v)) - ry
        assert j0 >= 0 and i0 >= 0 and j0 + 2 * rx < wb and i0 + 2 * ry < hb
        c = centroid(binned[i0:i0 + 2 * ry + 1, j0:j0 + 2 * rx + 1]) + [j0, i0]
        np.testing.assert_allclose(c, [u, v], rtol=0, atol=1e-6)
        # and the relation to the full image: x_full = b * x_binned + (b - 1) / 2 + offset
        np.testing.assert_allclose(uvf, [bx * u + (bx - 1) / 2 + x0, by * v + (by - 1) / 2 + y0],
                                   rtol=0, atol=1e-9)


def test_equivalent_distortion_models_are_accepted():
    cam = skewed_camera()
    f = camera_info_fields(cam)
    rational = {**f, "distortion_model": "rational_polynomial", "d": f["d"] + [0.0, 0.0, 0.0]}
    assert camera_from_info(rational, "C3", cam.R, cam.t) == cam
    for model, d in (("", []), ("none", [0.0] * 5)):
        c = camera_from_info({**f, "distortion_model": model, "d": d}, "C3", cam.R, cam.t)
        assert not c.distorted and c.fx == cam.fx and c.skew == cam.skew


@pytest.mark.parametrize(
    "change, message",
    [
        ({"distortion_model": "equidistant", "d": [0.1, 0.0, 0.0]},
         "field 'd' must have 4 values, got 3"),
        ({"distortion_model": "rational_polynomial", "d": [0.1] * 5},
         "field 'd' must have 8 values, got 5"),
        ({"distortion_model": "fov", "d": [0.1]},
         "field 'distortion_model' is 'fov'; supported: plumb_bob, rational_polynomial, "
         "equidistant"),
        ({"d": [0.1, 0.0, 0.0, 0.0]}, "field 'd' must have 5 values, got 4"),
        ({"distortion_model": "none", "d": [0.1, 0, 0, 0, 0]}, "field 'd' is non-zero"),
        ({"k": [0.0] * 9}, r"uncalibrated camera \(field 'k' has K\[0\] == 0\)"),
        ({"k": [765.0, 0, 327.5, 0, 764.0, 244.5, 0, 0, 2.0]}, "field 'k' is not an intrinsic"),
        ({"k": [765.0, 0, 327.5, 0, 764.0]}, "field 'k' must have 9 values, got 5"),
        ({"k": [765.0, 0, math.nan, 0, 764.0, 244.5, 0, 0, 1.0]}, "field 'k' has non-finite"),
        ({"d": [-0.25, math.inf, 0, 0, 0]}, "field 'd' has non-finite"),
        ({"p": [math.nan] * 12}, "field 'p' has non-finite"),
        ({"r": [1.0] * 8}, "field 'r' must have 0 or 9 values, got 8"),
        ({"width": 0}, "field 'width' must be a positive integer"),
        ({"height": -490}, "field 'height' must be a positive integer"),
        ({"binning_x": -1}, "field 'binning_x' must be a non-negative integer"),
        ({"roi": {"x_offset": 600, "y_offset": 0, "width": 100, "height": 100}},
         "field 'roi' .* outside the 656x490"),
        ({"roi": {"x_offset": 5, "y_offset": 0, "width": 0, "height": 0}},
         "field 'roi' .* is empty"),
        ({"k": None}, "field 'k' is not numeric"),
    ],
)
def test_bad_camera_info_names_the_field(change, message):
    cam = skewed_camera()
    info = {**camera_info_fields(cam), **change}
    with pytest.raises(CalibrationError, match=f"CameraInfo of camera 'C3': {message}"):
        camera_from_info(info, "C3", cam.R, cam.t)


def test_missing_field_and_negative_focal_length():
    cam = skewed_camera()
    info = camera_info_fields(cam)
    del info["k"]
    with pytest.raises(CalibrationError, match="CameraInfo of camera 'C3': missing field 'k'"):
        camera_from_info(info, "C3", cam.R, cam.t)
    info = camera_info_fields(cam)
    info["k"][4] = -764.0
    with pytest.raises(CalibrationError, match="focal lengths must be positive"):
        camera_from_info(info, "C3", cam.R, cam.t)


def test_camera_package_imports_no_ros():
    banned = ("rclpy", "sensor_msgs", "geometry_msgs", "rosbags", "hppf_ros.data")
    code = (f"import sys, hppf_ros.camera; banned = {banned!r}; "
            "bad = [m for m in sys.modules for b in banned if m == b or m.startswith(b + '.')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
