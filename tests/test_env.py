import json
import math
from dataclasses import asdict

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from robot.env import OBSERVATION_SIZE, EnvConfig, LegibleReachEnv
from robot.files import jsonable
from robot.kinematics import InverseKinematics
from robot.legibility import goal_probabilities
from robot.limits import XARM6_LIMITS, motion_peaks
from robot.model import START_QPOS
from robot.reward import RewardConfig, reward_from_quantities
from robot.rollout import rollout
from robot.scenario import Scenario, ScenarioSampling, sample_scenario
from robot.viewpoint import Viewpoint, ViewpointRange

# Eq. 1 with the paper's constants, written out here rather than read from RewardConfig.
PAPER_ALPHA = (6.0, 3.0, 0.5, 1.0)
PAPER_BETA = (0.1, 0.0)


def eq1_from_mujoco_state(env: LegibleReachEnv, beta: tuple[float, float] = PAPER_BETA) -> tuple[float, float]:
    """Eq. 1 computed from the MuJoCo state alone, without robot.reward or robot.viewpoint: the
    tool tip from its site, the objects from their mocap bodies, the goal orientation from the
    start pose's kinematics, the rotation angle from rotation matrices (not quaternions), and
    the projected distance as the distance perpendicular to the viewing direction (orthographic
    views). Returns (reward, d_goal)."""
    m, d = env.model, env.data
    tip = d.site("tool_tip").xpos.copy()
    tip_rotation = d.site("tool_tip").xmat.reshape(3, 3)
    goal = d.mocap_pos[m.body("goal").mocapid[0]]
    distraction = d.mocap_pos[m.body("distraction").mocapid[0]]
    start = mujoco.MjData(m)
    start.qpos[:6] = START_QPOS
    mujoco.mj_kinematics(m, start)
    goal_rotation = start.site("tool_tip").xmat.reshape(3, 3)
    cos_angle = (np.trace(goal_rotation.T @ tip_rotation) - 1.0) / 2.0
    e_rot = math.acos(min(1.0, max(-1.0, cos_angle)))
    viewpoint = env.scenario.viewpoint
    assert viewpoint.distance is None, "this check covers orthographic views"
    az, el = math.radians(viewpoint.azimuth), math.radians(viewpoint.elevation)
    forward = -np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    offset = tip - distraction
    d_distract = float(np.linalg.norm(offset - (offset @ forward) * forward))
    d_goal = float(np.linalg.norm(tip - goal))
    a1, a2, a3, a4 = PAPER_ALPHA
    g = lambda x, y: -1.0 if x <= y else 0.0  # noqa: E731  (Eq. 2)
    return -a1 * d_goal + a2 * g(d_distract, beta[0]) - a3 * e_rot + a4 * g(tip[2], beta[1]), d_goal


def test_gymnasium_and_sb3_env_checkers_pass():
    check_env(gym.make("LegibleReach-v1").unwrapped, skip_render_check=True)
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(LegibleReachEnv(), warn=False)


def test_registered_versions():
    assert gym.make("LegibleReach-v1").unwrapped.config.version == "v1"
    v0 = gym.make("LegibleReach-v0").unwrapped.config
    assert v0.version == "v0" and v0.limits is None


def test_episode_is_100_steps_of_40ms_and_info_has_every_reward_term():
    env = LegibleReachEnv()
    obs, info = env.reset(seed=3)
    assert obs.shape == (OBSERVATION_SIZE,) and env.dt == pytest.approx(0.04)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            break
    assert steps == 100 and info["time"] == pytest.approx(4.0)
    assert {"reward_goal", "reward_distraction", "reward_rotation", "reward_table", "is_success",
            "is_success_10cm", "d_goal", "d_distract", "e_rot", "tip_height"} <= set(info)


@pytest.mark.parametrize("viewpoint", ["side", "top", "-45,30"])
def test_reward_is_equation_1_of_the_mujoco_state_under_random_torques(viewpoint):
    """Every step's reward, and success, against the independent computation above."""
    env = LegibleReachEnv()
    rng = np.random.default_rng(1)
    env.reset(seed=5, options={"viewpoint": viewpoint})
    distances = []
    for _ in range(100):
        _, reward, _, _, info = env.step(rng.uniform(-0.6, 0.6, 6))
        expected, d_goal = eq1_from_mujoco_state(env)
        assert reward == pytest.approx(expected, abs=1e-6)
        assert info["is_success"] == (d_goal <= 0.02)
        distances.append(d_goal)
    assert np.ptp(distances) > 0.05  # the arm moved: the check saw many different states


def test_reward_is_equation_1_where_each_indicator_fires():
    """A guided reach (position control, IK targets) that passes low over the distraction and
    then goes to the goal, with beta_2 raised to 5 cm so the table term fires above the table:
    both indicator terms are seen on and off, and every step matches the MuJoCo state."""
    beta = (0.1, 0.05)
    env = LegibleReachEnv(control_mode="position", reward=RewardConfig(table_height=beta[1]))
    scenario = Scenario(goal=(0.55, 0.1, 0.01), distraction=(0.45, -0.1, 0.01), viewpoint=Viewpoint.preset("side"))
    env.reset(options={"scenario": scenario})
    ik = InverseKinematics()
    start_quat = env.tool_tip()[1]
    waypoints = [(0.45, -0.1, 0.04), (0.45, -0.1, 0.2), (0.55, 0.1, 0.2), (0.55, 0.1, 0.03)]
    q, fired = START_QPOS.copy(), {"distraction": set(), "table": set(), "success": set()}
    for point in waypoints:
        q, err = ik.solve(np.array(point), start_quat, q)
        assert err < 1e-3
        for _ in range(20):
            _, reward, _, _, info = env.step(q)
            expected, d_goal = eq1_from_mujoco_state(env, beta)
            assert reward == pytest.approx(expected, abs=1e-6)
            fired["distraction"].add(info["reward_distraction"] < 0)
            fired["table"].add(info["reward_table"] < 0)
            fired["success"].add(bool(info["is_success"]))
    assert fired == {"distraction": {True, False}, "table": {True, False}, "success": {True, False}}


def test_reward_from_quantities_hand_values():
    """The function the env calls, on values worked out by hand."""
    terms = reward_from_quantities(d_goal=0.2, d_distract=0.05, e_rot=0.4, height=0.1)
    assert terms["reward"] == pytest.approx(-6 * 0.2 - 3 - 0.5 * 0.4 + 0)
    assert reward_from_quantities(0.0, 0.1, 0.0, 0.0)["reward"] == pytest.approx(-3 - 1)  # x <= y fires
    assert reward_from_quantities(0.0, 0.1001, 0.0, 0.0001)["reward"] == 0.0
    with pytest.raises(ValueError, match="goal belief"):
        reward_from_quantities(0.1, 0.2, 0.0, 0.1, RewardConfig(legibility_weight=1.0))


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


def test_position_mode_tracks_joint_targets():
    env = LegibleReachEnv(control_mode="position")
    env.reset(seed=0)
    target = np.array([0.3, -0.3, -1.0, 0.2, 1.3, 0.1])
    for _ in range(25):
        env.step(target)
    assert np.abs(env.data.qpos[:6] - target).max() < 0.01


@pytest.mark.parametrize("config", [
    EnvConfig(),
    EnvConfig.v0(),
    EnvConfig(start_qpos=(0.1, -0.4, -0.5, 0.0, 0.9, 0.0), position_kp=(500.0,) * 6, max_joint_speed=None,
              sampling=ScenarioSampling(viewpoints=("side",), viewpoint_range=ViewpointRange(azimuth=(-90.0, 0.0))),
              reward=RewardConfig(legibility_weight=4.0)),
], ids=["v1", "v0", "custom"])
def test_a_config_survives_a_json_round_trip(config):
    """config.json holds asdict(config) as JSON: every tuple comes back a list, every nested
    config a dict; the config built from it is the original (a policy runs on what it learned)."""
    data = json.loads(json.dumps(jsonable(asdict(config))))
    assert EnvConfig.from_dict(data) == config
    assert EnvConfig(**data) == config
    hash(EnvConfig(**data))  # frozen and hashable, as the original


def test_a_config_without_a_version_is_v0():
    data = {key: value for key, value in jsonable(asdict(EnvConfig())).items() if key not in ("version", "limits")}
    assert EnvConfig.from_dict(data) == EnvConfig.v0()
    del data["max_joint_speed"]  # written before the motor model: ideal torque sources
    assert EnvConfig.from_dict(data) == EnvConfig.v0(max_joint_speed=None)


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="control_mode"):
        LegibleReachEnv(control_mode="velocity")
    with pytest.raises(ValueError, match="version"):
        EnvConfig(version="v9")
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
    """v0: full torque on every joint for 1 s: ideal torque sources spin joints far past the
    real xArm6's 180 deg/s; the torque-speed line holds them near it without slowing the start."""
    def peak_speed(env: LegibleReachEnv) -> tuple[float, float]:
        env.reset(seed=0)
        peak, first_step = 0.0, None
        for i in range(25):
            env.step(np.ones(6) if i < 12 else -np.ones(6))
            peak = max(peak, float(np.abs(env.data.qvel[:6]).max()))
            first_step = first_step if first_step is not None else float(np.abs(env.data.qvel[0]))
        return peak, first_step

    ideal_peak, _ = peak_speed(LegibleReachEnv(EnvConfig.v0(max_joint_speed=None)))
    limited_peak, first = peak_speed(LegibleReachEnv(EnvConfig.v0()))
    assert ideal_peak > 10.0
    assert np.pi * 0.9 < limited_peak < np.pi * 1.15
    assert first > 0.8 * np.pi  # 90% of the speed within one 40 ms action
    with pytest.raises(ValueError, match="max_joint_speed"):
        LegibleReachEnv(max_joint_speed=0)


def bang_bang_rollout(config: EnvConfig, seed: int):
    """An episode of full-torque actions (each joint +-1), switching at random every 1-10
    actions: the hardest thing a torque policy can ask of the arm."""
    rng = np.random.default_rng(seed)
    action, hold = np.ones(6), 0

    def policy(_obs, _step):
        nonlocal action, hold
        if hold == 0:
            action, hold = rng.choice([-1.0, 1.0], 6), int(rng.integers(1, 11))
        hold -= 1
        return action

    scenario = Scenario.sample(seed, viewpoint=Viewpoint.preset("side"))
    return rollout(LegibleReachEnv(config), policy, scenario, "bang-bang")


def test_v1_governor_keeps_bang_bang_torque_episodes_within_the_arms_limits():
    for seed in range(6):
        v1 = bang_bang_rollout(EnvConfig(), seed)
        peaks = motion_peaks(v1.times, v1.joints, v1.tip_positions, XARM6_LIMITS)
        assert peaks.within_limits, (seed, peaks)
        assert peaks.joint_speed <= np.pi * (1 + 1e-6) and peaks.tool_speed <= 1.0 + 1e-6
        # the governor limits the motion, it does not freeze it: the tool runs near its 1 m/s
        assert peaks.joint_speed > 0.5 * np.pi and peaks.tool_speed > 0.9


def test_v0_exceeds_the_limits_on_the_same_episodes():
    """Without the governor the same episodes drive joints past 180 deg/s and the tool tip at
    3.5-5 m/s (the motor model alone caps only each joint's own speed, near 3.3-4 rad/s)."""
    for seed in range(6):
        v0 = bang_bang_rollout(EnvConfig.v0(), seed)
        peaks = motion_peaks(v0.times, v0.joints, v0.tip_positions, XARM6_LIMITS)
        assert not peaks.within_limits
        assert peaks.joint_speed > np.pi and peaks.tool_speed > 3.0, (seed, peaks)


@pytest.mark.parametrize("config", [EnvConfig(), EnvConfig.v0()], ids=["v1", "v0"])
def test_zero_action_holds_the_start_pose(config):
    env = LegibleReachEnv(config)
    env.reset(seed=0)
    start = env.data.qpos[:6].copy()
    for _ in range(25):
        env.step(np.zeros(6))
    assert np.abs(env.data.qpos[:6] - start).max() < 1e-6


def test_goal_never_lies_inside_the_distractions_band_as_the_observer_sees_it():
    """With the paper's ranges a third of side-view scenes would put the goal within beta_1 of
    the distraction in the projected plane, where Eq. 1 rewards staying away from the goal."""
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


@pytest.mark.parametrize("viewpoint", ["-45,30", "30,60", "-45,45,1.5"])
def test_sampler_checks_the_scene_it_returns_for_non_symmetric_viewpoints(viewpoint):
    """A viewpoint that is not symmetric about the x-z plane sees a mirrored scene differently:
    the check must be on the scene returned (61 of 2,000 broke the rule when it was not)."""
    view = Viewpoint.parse(viewpoint)
    rng = np.random.default_rng(0)
    scenes = [sample_scenario(rng, viewpoint=view) for _ in range(2000)]
    separations = [view.projected_distance(np.array(s.goal), np.array(s.distraction)) for s in scenes]
    assert min(separations) >= ScenarioSampling().min_projected_separation
    assert {np.sign(s.goal[1]) for s in scenes} == {-1.0, 1.0}  # both mirror images were returned


def test_rollout_streams_every_state_to_on_step():
    seen = []
    trajectory = rollout(LegibleReachEnv(), lambda obs, step: np.zeros(6), Scenario.on_the_way("top"), "zero",
                         on_step=seen.append)
    assert len(seen) == len(trajectory) - 1 == 100
    np.testing.assert_allclose(seen[-1]["joints"], trajectory.joints[-1])
    np.testing.assert_allclose(seen[-1]["tip"], trajectory.tip_positions[-1])
    assert {"reward", "d_goal", "is_success", "time"} <= set(seen[0])


def test_progress_legibility_term_pays_each_stretch_of_progress_once():
    """The first rule ("end"): r_prog = W (P - 0.5) max(0, rho_best - rho), by hand on the
    function, and in the env on a path that goes towards the goal, back, and towards it again
    (the way back and the second way out earn nothing until the tool tip is closer than ever)."""
    config = RewardConfig(legibility_progress_weight=10.0, legibility_progress_rule="end")
    terms = reward_from_quantities(0.2, 0.3, 0.0, 0.1, config, goal_belief=0.8, progress=0.05)
    assert terms["reward_legibility_progress"] == pytest.approx(10 * 0.3 * 0.05)
    assert terms["reward"] == pytest.approx(-6 * 0.2 + 10 * 0.3 * 0.05)
    assert terms["progress"] == 0.05 and "reward_legibility" not in terms
    with pytest.raises(ValueError, match="progress"):
        reward_from_quantities(0.2, 0.3, 0.0, 0.1, config, goal_belief=0.8)
    with pytest.raises(ValueError, match="negative"):
        reward_from_quantities(0.2, 0.3, 0.0, 0.1, config, goal_belief=0.8, progress=-0.01)
    with pytest.raises(ValueError, match=">= 0"):
        RewardConfig(legibility_progress_weight=-1.0)

    env = LegibleReachEnv(control_mode="position", reward=config)
    scenario = Scenario.on_the_way("side")
    _, info = env.reset(options={"scenario": scenario})
    assert info["progress"] == 0.0 and info["reward_legibility_progress"] == 0.0
    start_d = info["d_goal"]
    start_q, start_tip = env.data.qpos[:6].copy(), env.tool_tip()[0]
    halfway = 0.5 * (start_tip + np.asarray(scenario.goal)) + np.array([0.0, 0.0, 0.05])
    toward, _ = InverseKinematics().solve(halfway, env.tool_tip()[1], start_q)
    seen = []
    for target in [toward] * 15 + [start_q] * 15 + [toward] * 15:
        _, reward, _, _, info = env.step(target)
        seen.append(info)
        view = scenario.viewpoint
        belief = goal_probabilities(view.project(np.stack([start_tip, env.tool_tip()[0]])),
                                    view.project(np.array([scenario.goal, scenario.distraction])))[1, 0]
        assert info["goal_belief"] == pytest.approx(belief)
        assert info["reward_legibility_progress"] == pytest.approx(10 * (info["goal_belief"] - 0.5) * info["progress"])
    d = np.array([i["d_goal"] for i in seen])
    assert d[14] < start_d - 0.05, "the first stretch must get closer to the goal"
    assert d[29] > d[14] + 0.03, "and the way back further away again"
    best = np.minimum.accumulate(np.concatenate([[start_d], d])) / start_d
    np.testing.assert_allclose([i["progress"] for i in seen], best[:-1] - best[1:], atol=1e-12)
    way_back = [i["progress"] for i in seen[15:30]]
    assert max(way_back) == 0.0
    total = sum(i["progress"] for i in seen)
    assert total == pytest.approx(1 - d.min() / start_d)


def test_the_score_rule_pays_progress_weighted_as_the_score_weights_it():
    """The default rule weights progress by M, the legibility score's weight under equal timing
    (M(0.1) = 0.43, M(0.5) = 0.75, M(1) = 1), and pays each step at a belief between the beliefs
    at its two ends (nearer the first on the steep first stretch); out, back and out again pays
    only the progress beyond the best so far."""
    from robot.reward import progress_measure, progress_payment

    assert RewardConfig().legibility_progress_rule == "score"
    assert progress_measure(np.array([0.0, 0.1, 0.5, 1.0])) == pytest.approx([0.0, 0.4324, 0.75, 1.0], abs=1e-3)
    assert np.all(np.diff(progress_measure(np.linspace(0, 1, 101))) > 0)
    # Near both ends sigma ~ 10 tau^3: M stays monotone and exact there (M ~ 2 (sigma / 10)^(1/3)).
    near = np.concatenate([np.logspace(-18, -0.302, 500), 1 - np.logspace(-0.302, -15, 500)])
    assert np.all(np.diff(progress_measure(near)) >= 0)
    assert progress_measure(1e-13) == pytest.approx(2 * np.cbrt(1e-14), rel=1e-6)
    assert progress_payment("trapezoid", 0.5, 0.7, 0.5, 0.5 - 1e-9)[0] == 0.6  # no rounding on tiny steps
    assert progress_measure(0.3, "trapezoid") == pytest.approx(0.3)
    assert progress_payment("trapezoid", 0.5, 0.7, 1.0, 0.9)[0] == pytest.approx(0.6)  # the mean belief
    assert progress_payment("end", 0.5, 0.7, 1.0, 0.9)[0] == pytest.approx(0.7)
    first_step = progress_payment("score", 0.5, 0.7, 1.0, 0.9)
    assert 0.5 < first_step[0] < 0.56 and first_step[1] == pytest.approx(0.4324, abs=1e-3)
    with pytest.raises(ValueError, match="legibility_progress_rule"):
        RewardConfig(legibility_progress_weight=1.0, legibility_progress_rule="middle")

    env = LegibleReachEnv(control_mode="position", reward=RewardConfig(legibility_progress_weight=10.0))
    scenario = Scenario.on_the_way("top")
    _, info = env.reset(options={"scenario": scenario})
    start_d, start_q, start_tip = info["d_goal"], env.data.qpos[:6].copy(), env.tool_tip()[0]
    target, _ = InverseKinematics().solve(0.5 * (start_tip + np.asarray(scenario.goal)), env.tool_tip()[1], start_q)
    seen = [env.step(q)[4] for q in [target] * 15 + [start_q] * 15 + [target] * 15]
    beliefs = np.array([0.5] + [i["goal_belief"] for i in seen])
    best = np.minimum.accumulate(np.concatenate([[start_d], [i["d_goal"] for i in seen]])) / start_d
    made = progress_measure(1 - best[1:]) - progress_measure(1 - best[:-1])
    np.testing.assert_allclose([i["progress"] for i in seen], made, atol=1e-12)
    paid, _ = progress_payment("score", beliefs[:-1], beliefs[1:], best[:-1], best[1:])
    low, high = np.minimum(beliefs[:-1], beliefs[1:]), np.maximum(beliefs[:-1], beliefs[1:])
    assert np.all((paid >= low - 1e-12) & (paid <= high + 1e-12))
    np.testing.assert_allclose([i["reward_legibility_progress"] for i in seen], 10 * (paid - 0.5) * made, atol=1e-12)
    assert max(i["progress"] for i in seen[15:30]) == 0.0
    assert sum(i["progress"] for i in seen) == pytest.approx(progress_measure(1 - best.min()))


def test_a_config_json_with_the_progress_term_and_no_rule_means_the_first_rule():
    """Runs trained before the rule existed recorded only the weight: they were paid by "end",
    and the run-folder check must see that (a config without the term keeps the default)."""
    recorded = jsonable(asdict(EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0))))
    del recorded["reward"]["legibility_progress_rule"]
    assert EnvConfig.from_dict(recorded).reward.legibility_progress_rule == "end"
    assert EnvConfig(reward=recorded["reward"]).reward.legibility_progress_rule == "end"  # a dict, however it comes
    plain = jsonable(asdict(EnvConfig()))
    del plain["reward"]["legibility_progress_rule"]
    assert EnvConfig.from_dict(plain).reward.legibility_progress_rule == "score"


def test_the_progress_record_restarts_with_every_episode_and_the_per_step_term_is_unchanged():
    """A second reset pays the progress of its own episode again from rho = 1 (the record is
    per episode); a config with only the per-step term pays as it did before the progress term
    existed (no progress key, reward_legibility = w (P - 0.5)); the progress weight survives
    config.json."""
    env = LegibleReachEnv(control_mode="position", reward=RewardConfig(legibility_progress_weight=10.0))
    scenario = Scenario.on_the_way("top")
    totals = []
    for _ in range(2):
        env.reset(options={"scenario": scenario})
        start_q, tip = env.data.qpos[:6].copy(), env.tool_tip()
        target, _ = InverseKinematics().solve(0.5 * (tip[0] + np.asarray(scenario.goal)), tip[1], start_q)
        infos = [env.step(target)[4] for _ in range(20)]
        totals.append((sum(i["progress"] for i in infos), sum(i["reward_legibility_progress"] for i in infos)))
    assert totals[0][0] > 0.2 and totals[1] == pytest.approx(totals[0])  # the progress and what it paid

    per_step = LegibleReachEnv(reward=RewardConfig(legibility_weight=4.0))
    per_step.reset(options={"scenario": scenario})
    _, reward, _, _, info = per_step.step(np.full(6, 0.3))
    assert "progress" not in info and "reward_legibility_progress" not in info
    assert info["reward_legibility"] == pytest.approx(4.0 * (info["goal_belief"] - 0.5))
    assert reward == pytest.approx(sum(info[k] for k in ("reward_goal", "reward_distraction", "reward_rotation",
                                                          "reward_table", "reward_legibility")))

    config = EnvConfig(reward=RewardConfig(legibility_progress_weight=100.0))
    assert EnvConfig.from_dict(json.loads(json.dumps(jsonable(asdict(config))))) == config


def test_the_arc_rule_measures_progress_along_the_path_and_pays_what_progress_legibility_integrates():
    """Under ``"arc"`` the env's progress is s / (s + d_goal) (s the path travelled), paid once per
    stretch with the score rule's measure; summed over an episode its payments are what
    ``progress_legibility(rule="arc")`` integrates over the rolled-out trajectory, and a detour
    that moves the tool without bringing it closer still advances the progress (equal timing
    spends time on it), unlike the goal-distance rules."""
    from robot.kinematics import InverseKinematics
    from robot.legibility import progress_legibility
    from robot.reward import remaining_progress
    from robot.rollout import rollout

    reward = RewardConfig(legibility_progress_weight=10.0, legibility_progress_rule="arc")
    env = LegibleReachEnv(control_mode="position", reward=reward)
    scenario = Scenario.on_the_way("side")
    _, info = env.reset(options={"scenario": scenario})
    start_q, start_tip = env.data.qpos[:6].copy(), env.tool_tip()[0]
    up = start_tip + np.array([0.0, 0.0, 0.08])  # straight up: no closer to the goal (it lies below)
    target, _ = InverseKinematics().solve(up, env.tool_tip()[1], start_q)
    rising = [env.step(target)[4] for _ in range(10)]
    assert rising[-1]["d_goal"] >= info["d_goal"] - 1e-3 and sum(i["progress"] for i in rising) > 0.01
    assert remaining_progress("arc", 0.3, 0.3, travelled=0.1) == pytest.approx(0.75)
    assert remaining_progress("score", 0.3, 0.4, travelled=0.1) == pytest.approx(0.75)

    seen: list = []
    planner_env = LegibleReachEnv(control_mode="position", reward=reward)
    goal_q, _ = InverseKinematics().solve(np.asarray(scenario.goal) + [0, 0, 0.02], env.tool_tip()[1], start_q)
    path = [start_q + (goal_q - start_q) * min(1.0, k / 40) for k in range(60)]
    trajectory = rollout(planner_env, lambda _obs, step: path[min(step, len(path) - 1)], scenario, "test",
                         on_step=seen.append)
    paid = sum(i["reward_legibility_progress"] for i in seen) / 10.0
    assert paid == pytest.approx(progress_legibility(trajectory, scenario.viewpoint, rule="arc"), abs=1e-6)
