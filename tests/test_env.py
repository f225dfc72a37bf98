import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from robot.env import OBSERVATION_SIZE, LegibleReachEnv
from robot.reward import RewardConfig, reward_terms
from robot.scenario import Scenario
from robot.viewpoint import Viewpoint


def test_gymnasium_and_sb3_env_checkers_pass():
    check_env(gym.make("LegibleReach-v0").unwrapped, skip_render_check=True)
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(LegibleReachEnv(), warn=False)


def test_episode_is_100_steps_of_40ms_and_info_has_every_reward_term():
    env = LegibleReachEnv()
    obs, info = env.reset(seed=3)
    assert obs.shape == (OBSERVATION_SIZE,) and env.dt == pytest.approx(0.04)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        terms = sum(info[k] for k in ("reward_goal", "reward_distraction", "reward_rotation", "reward_table"))
        assert reward == pytest.approx(terms)
        steps += 1
        if terminated or truncated:
            break
    assert steps == 100 and info["time"] == pytest.approx(4.0)
    assert {"is_success", "is_success_10cm", "d_goal", "d_distract", "e_rot", "tip_height"} <= set(info)


def test_reset_is_seeded_and_options_fix_the_scenario():
    env = LegibleReachEnv()
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    scenario = Scenario.on_the_way("top")
    obs, _ = env.reset(options={"scenario": scenario})
    np.testing.assert_allclose(obs[19:22], scenario.goal, atol=1e-6)
    np.testing.assert_allclose(obs[33:36], [0, 0, -1], atol=1e-6)
    obs, _ = env.reset(seed=1, options={"viewpoint": "side", "goal": (0.55, 0.05, 0.01)})
    np.testing.assert_allclose(obs[19:22], [0.55, 0.05, 0.01], atol=1e-6)


def test_sampling_stays_in_the_papers_ranges():
    from robot.scenario import ScenarioSampling

    env = LegibleReachEnv(sampling=ScenarioSampling(mirror_probability=0.0, min_projected_separation=None))
    for seed in range(200):
        env.reset(seed=seed)
        g, d = np.array(env.scenario.goal), np.array(env.scenario.distraction)
        assert 0.25 <= g[0] <= 0.75 and 0.0 <= g[1] <= 0.2 and g[2] == 0.01
        assert 0.25 <= d[0] <= 0.75 and -0.2 <= d[1] <= 0.0
        assert env.scenario.viewpoint.name in ("side", "top")
    mirrored = LegibleReachEnv()
    sides = set()
    for seed in range(50):
        mirrored.reset(seed=seed)
        sides.add(np.sign(mirrored.scenario.goal[1]))
    assert sides == {-1.0, 1.0}


def test_reward_matches_equation_1():
    side = Viewpoint.preset("side")
    quat = np.array([0, 1.0, 0, 0])
    goal, distraction = np.array([0.6, 0, 0.01]), np.array([0.4, 0.3, 0.01])
    tip = np.array([0.45, 0.0, 0.05])  # 5 cm above the distraction in the side view
    t = reward_terms(tip, quat, goal, quat, distraction, side)
    assert t["d_distract"] == pytest.approx(np.hypot(0.05, 0.04))  # y is invisible from the side
    assert t["reward_distraction"] == -3.0 and t["reward_table"] == 0.0 and t["reward_rotation"] == 0
    assert t["reward_goal"] == pytest.approx(-6 * np.linalg.norm(tip - goal))
    low = reward_terms(tip * [1, 1, -1], quat, goal, quat, distraction, side, RewardConfig())
    assert low["reward_table"] == -1.0
    # the same tip is far from the distraction seen from the top (0.3 m in y)
    assert reward_terms(tip, quat, goal, quat, distraction, Viewpoint.preset("top"))["reward_distraction"] == 0


def test_position_mode_tracks_joint_targets():
    env = LegibleReachEnv(control_mode="position")
    env.reset(seed=0)
    target = np.array([0.3, -0.3, -1.0, 0.2, 1.3, 0.1])
    for _ in range(25):
        env.step(target)
    assert np.abs(env.data.qpos[:6] - target).max() < 0.01


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="control_mode"):
        LegibleReachEnv(control_mode="velocity")
    env = LegibleReachEnv()
    with pytest.raises(RuntimeError):
        env.step(np.zeros(6))


def test_torque_scale_scales_the_effort_limits():
    from robot.model import EFFORT_LIMITS

    env = LegibleReachEnv(torque_scale=0.5)
    np.testing.assert_allclose(env.model.actuator_gear[:, 0], 0.5 * EFFORT_LIMITS)
    with pytest.raises(ValueError, match="torque_scale"):
        LegibleReachEnv(torque_scale=0)


def test_motor_model_caps_joint_speed_near_the_real_arms_limit():
    """Full torque on every joint for 1 s: ideal torque sources spin joints far past the real
    xArm6's 180 deg/s; the torque-speed line holds them near it without slowing the start much."""
    def peak_speed(env: LegibleReachEnv) -> tuple[float, float]:
        env.reset(seed=0)
        peak, first_step = 0.0, None
        for i in range(25):
            env.step(np.ones(6) if i < 12 else -np.ones(6))
            peak = max(peak, float(np.abs(env.data.qvel[:6]).max()))
            first_step = first_step if first_step is not None else float(np.abs(env.data.qvel[0]))
        return peak, first_step

    ideal_peak, _ = peak_speed(LegibleReachEnv(max_joint_speed=None))
    limited_peak, first = peak_speed(LegibleReachEnv())
    assert ideal_peak > 10.0
    assert np.pi * 0.9 < limited_peak < np.pi * 1.15
    assert first > 0.8 * np.pi  # 90% of the speed within one 40 ms action
    with pytest.raises(ValueError, match="max_joint_speed"):
        LegibleReachEnv(max_joint_speed=0)


def test_zero_action_holds_the_start_pose_with_the_motor_model():
    env = LegibleReachEnv()
    env.reset(seed=0)
    start = env.data.qpos[:6].copy()
    for _ in range(25):
        env.step(np.zeros(6))
    assert np.abs(env.data.qpos[:6] - start).max() < 1e-6


def test_goal_never_lies_inside_the_distractions_band_as_the_observer_sees_it():
    """With the paper's ranges a third of side-view scenes would put the goal within beta_1 of
    the distraction in the projected plane, where Eq. 1 rewards staying away from the goal."""
    from robot.scenario import ScenarioSampling, sample_scenario

    paper = ScenarioSampling(min_projected_separation=None)
    rng = np.random.default_rng(0)
    side = Viewpoint.preset("side")
    overlapping = np.mean([
        side.projected_distance(np.array(s.goal), np.array(s.distraction)) < 0.1
        for s in (sample_scenario(rng, paper, viewpoint=side) for _ in range(2000))])
    assert 0.3 < overlapping < 0.42  # analytically 1 - 0.8^2 = 0.36
    for seed in range(300):
        s = Scenario.sample(seed)
        assert s.viewpoint.projected_distance(np.array(s.goal), np.array(s.distraction)) >= 0.1


def test_rollout_streams_every_state_to_on_step():
    from robot.rollout import rollout

    seen = []
    trajectory = rollout(LegibleReachEnv(), lambda obs, step: np.zeros(6), Scenario.on_the_way("top"), "zero",
                         on_step=seen.append)
    assert len(seen) == len(trajectory) - 1 == 100
    np.testing.assert_allclose(seen[-1]["joints"], trajectory.joints[-1])
    np.testing.assert_allclose(seen[-1]["tip"], trajectory.tip_positions[-1])
    assert {"reward", "d_goal", "is_success", "time"} <= set(seen[0])
