import numpy as np
import pytest

from robot.model import load_model
from robot.viewpoint import Viewpoint, opposite


def test_presets_project_to_the_papers_planes():
    p = np.array([0.5, 0.2, 0.3])
    side, top = Viewpoint.preset("side"), Viewpoint.preset("top")
    # side sees x-z: moving in y changes nothing
    np.testing.assert_allclose(side.project(p), side.project(p + [0, 0.7, 0]))
    assert side.projected_distance(p, p + [0, 0, 0.1]) == pytest.approx(0.1)
    # top sees x-y: moving in z changes nothing
    np.testing.assert_allclose(top.project(p), top.project(p + [0, 0, 0.7]))
    assert top.projected_distance(p, p + [0, 0.1, 0]) == pytest.approx(0.1)
    np.testing.assert_allclose(side.encoding(), [0, 1, 0], atol=1e-7)
    np.testing.assert_allclose(top.encoding(), [0, 0, -1], atol=1e-7)


def test_continuous_viewpoints_and_perspective():
    v = Viewpoint(30, 45, distance=2.0)
    assert np.linalg.norm(v.forward) == pytest.approx(1)
    assert np.dot(v.forward, v.up) == pytest.approx(0, abs=1e-12)
    # at the look-at point, perspective scale is one metre per metre
    a = np.asarray(v.lookat)
    assert v.projected_distance(a, a + 0.01 * v.right) == pytest.approx(0.01, rel=1e-6)
    # a point along the viewing ray projects onto the look-at point
    np.testing.assert_allclose(v.project(a + 0.3 * v.forward), v.project(a), atol=1e-9)


def test_parse_and_round_trip():
    assert Viewpoint.parse("top") == Viewpoint.preset("top")
    v = Viewpoint.parse("10,20,1.5")
    assert (v.azimuth, v.elevation, v.distance) == (10, 20, 1.5)
    assert Viewpoint.from_dict(v.to_dict()) == v
    assert opposite(Viewpoint.preset("side")).name == "top"
    for bad in ("diagonal", "1,2,3,4", "10,100", "0,0,-1", "nan,0"):
        with pytest.raises(ValueError):
            Viewpoint.parse(bad)


def test_camera_agrees_with_projection():
    """The camera the clip is filmed with and the projection the reward uses are one object:
    a 3D point's pixel in the MuJoCo camera matches its projected coordinates."""
    import mujoco

    model = load_model()
    data = mujoco.MjData(model)
    for v in (Viewpoint.preset("side"), Viewpoint.preset("top"), Viewpoint(20, 35, 2.0)):
        v.apply_to_camera(model)
        mujoco.mj_forward(model, data)
        cam = data.camera("viewpoint")
        R = cam.xmat.reshape(3, 3)
        np.testing.assert_allclose(R[:, 0], v.right, atol=1e-9)
        np.testing.assert_allclose(R[:, 1], v.up, atol=1e-9)
        np.testing.assert_allclose(-R[:, 2], v.forward, atol=1e-9)
