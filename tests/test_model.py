"""The xArm6 model against UFACTORY's DH table, and the scene."""

import mujoco
import numpy as np
import pytest

from robot.model import EFFORT_LIMITS, JOINT_NAMES, START_QPOS, load_model, set_gravity_compensation

DH_D = [0.267, 0, 0, 0.3425, 0, 0.097]
DH_A = [0, 0.28948866, 0.0775, 0, 0.076, 0]
DH_ALPHA = [-np.pi / 2, 0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0]
DH_OFFSET = [0, -1.3849179, 1.3849179, 0, 0, 0]


def dh_forward(q):
    T = np.eye(4)
    for i in range(6):
        th = q[i] + DH_OFFSET[i]
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(DH_ALPHA[i]), np.sin(DH_ALPHA[i])
        T = T @ np.array([[ct, -st * ca, st * sa, DH_A[i] * ct], [st, ct * ca, -ct * sa, DH_A[i] * st],
                          [0, sa, ca, DH_D[i]], [0, 0, 0, 1]])
    return T


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_tcp_at_zero_matches_ufactory(model):
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("tcp").xpos, [0.207, 0.0, 0.112], atol=1e-6)


def test_tcp_matches_dh_forward_kinematics_over_random_configurations(model):
    data, rng = mujoco.MjData(model), np.random.default_rng(0)
    for _ in range(300):
        q = rng.uniform(model.jnt_range[:6, 0], model.jnt_range[:6, 1])
        data.qpos[:6] = q
        mujoco.mj_kinematics(model, data)
        T = dh_forward(q)
        assert np.linalg.norm(data.site("tcp").xpos - T[:3, 3]) < 1e-3
        np.testing.assert_allclose(data.site("tcp").xmat.reshape(3, 3), T[:3, :3], atol=1e-4)


def test_joint_names_limits_and_efforts(model):
    assert [model.joint(i).name for i in range(6)] == list(JOINT_NAMES)
    np.testing.assert_allclose(model.jnt_range[1], [-2.059, 2.0944])
    np.testing.assert_allclose(model.jnt_range[2], [-3.927, 0.19198])
    np.testing.assert_allclose(model.jnt_range[4], [-1.69297, np.pi], atol=1e-6)
    np.testing.assert_allclose(model.actuator_gear[:, 0], EFFORT_LIMITS)


def test_tool_tip_is_172mm_beyond_flange_and_start_pose_points_down(model):
    data = mujoco.MjData(model)
    data.qpos[:6] = START_QPOS
    mujoco.mj_kinematics(model, data)
    tcp, tip = data.site("tcp"), data.site("tool_tip")
    np.testing.assert_allclose(np.linalg.norm(tip.xpos - tcp.xpos), 0.172, atol=1e-9)
    assert abs(tip.xpos[2] - 0.3) < 0.01
    np.testing.assert_allclose(tip.xmat.reshape(3, 3)[:, 2], [0, 0, -1], atol=1e-3)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0


def test_gravity_compensation_holds_the_arm_and_is_switchable():
    for enabled, should_hold in ((True, True), (False, False)):
        model = load_model(gravity_compensation=enabled)
        data = mujoco.MjData(model)
        data.qpos[:6] = START_QPOS
        mujoco.mj_step(model, data, nstep=500)
        drift = np.abs(data.qpos[:6] - START_QPOS).max()
        assert (drift < 1e-3) == should_hold, drift
    model = load_model()
    set_gravity_compensation(model, False)
    assert model.body_gravcomp.max() == 0
