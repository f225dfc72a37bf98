"""The capped, shaped goal term (``RewardConfig.goal_distance_cap``): Eq. 1's goal term within the
cap, a constant cost per step beyond it, and a potential-based shaping whose discounted sum
depends only on where an episode starts and ends, so that a slower path along the same geometry
is charged a1 * c per extra step instead of a1 * d_goal."""

import json
from dataclasses import asdict

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import app
from planners.sac import SACConfig
from planners.sac_runs import default_run_dir, describe_training, run_kind
from robot.env import EnvConfig, LegibleReachEnv
from robot.files import jsonable
from robot.reward import RewardConfig, reward_from_quantities

A1 = 6.0  # the paper's alpha_1, written out
CAP = 0.02


def capped(**overrides):
    return RewardConfig(**{"goal_distance_cap": CAP, "shaping_discount": 0.99, **overrides})


def test_the_capped_goal_term_by_hand():
    far = reward_from_quantities(0.30, 0.5, 0.0, 0.1, capped(), previous_d_goal=0.35)
    assert far["reward_goal"] == pytest.approx(-A1 * CAP)
    assert far["reward_goal_shaping"] == pytest.approx(A1 * ((0.35 - CAP) - 0.99 * (0.30 - CAP)))
    assert far["reward"] == pytest.approx(far["reward_goal"] + far["reward_goal_shaping"])
    near = reward_from_quantities(0.01, 0.5, 0.0, 0.1, capped(), previous_d_goal=0.015)
    assert near["reward_goal"] == pytest.approx(-A1 * 0.01), "within the cap it is Eq. 1's term"
    assert near["reward_goal_shaping"] == 0.0
    with pytest.raises(ValueError, match="distance before the step"):
        reward_from_quantities(0.3, 0.5, 0.0, 0.1, capped())


def test_eq1_is_the_default_and_has_no_shaping_term():
    terms = reward_from_quantities(0.30, 0.5, 0.0, 0.1, RewardConfig(), previous_d_goal=0.35)
    assert terms["reward_goal"] == pytest.approx(-A1 * 0.30)
    assert "reward_goal_shaping" not in terms
    assert RewardConfig().goal_distance_cap is None


@pytest.mark.parametrize("bad", [{"goal_distance_cap": 0.0}, {"goal_distance_cap": -0.01},
                                 {"shaping_discount": 0.0}, {"shaping_discount": 1.5}])
def test_bad_settings_are_refused(bad):
    with pytest.raises(ValueError):
        capped(**bad)


def test_sac_refuses_a_shaping_discount_that_is_not_its_gamma():
    env = EnvConfig(reward=capped(shaping_discount=0.95))
    with pytest.raises(ValueError, match="must equal gamma"):
        SACConfig(gamma=0.99, env=env)
    SACConfig(gamma=0.95, env=env)
    SACConfig(gamma=0.99)  # without the cap the discount plays no part


def _goal_returns(distances, config, gamma):
    """Discounted sums of (r_goal, r_goal_shaping) along a sequence of goal distances."""
    goal = shaping = 0.0
    for t, (before, after) in enumerate(zip(distances[:-1], distances[1:], strict=True)):
        terms = reward_from_quantities(after, 0.5, 0.0, 0.1, config, previous_d_goal=before)
        goal += gamma**t * terms["reward_goal"]
        shaping += gamma**t * terms.get("reward_goal_shaping", 0.0)
    return goal, shaping


def test_a_slower_path_costs_a1_times_the_cap_per_extra_step_not_a1_times_the_distance():
    """The same straight approach from 40 cm, arriving in 15 steps or in 25 (then holding at 5 mm
    to step 100): Eq. 1 charges the slower one about 10 steps of the distance, the capped term
    at most 10 steps of a1 * c."""
    gamma = 0.99

    def approach(steps):
        return np.concatenate([np.linspace(0.40, 0.005, steps + 1), np.full(100 - steps, 0.005)])

    fast, slow = approach(15), approach(25)
    eq1_fast, eq1_slow = (_goal_returns(d, RewardConfig(), gamma)[0] for d in (fast, slow))
    capped_fast, capped_slow = (sum(_goal_returns(d, capped(), gamma)) for d in (fast, slow))
    assert eq1_fast - eq1_slow > 5.0
    assert 0 < capped_fast - capped_slow <= 10 * A1 * CAP
    # The shaping's discounted sum telescopes: a1 (max(d_0 - c, 0) - gamma^T max(d_T - c, 0)).
    for path in (fast, slow):
        assert _goal_returns(path, capped(), gamma)[1] == pytest.approx(A1 * (0.40 - CAP))


def test_in_the_env_the_terms_are_in_info_and_the_shaping_telescopes():
    config = capped(legibility_progress_weight=150.0, legibility_progress_rule="arc")
    env = LegibleReachEnv(EnvConfig(reward=config))
    rng = np.random.default_rng(3)
    _, info = env.reset(seed=3)
    distances, shaping = [info["d_goal"]], 0.0
    for t in range(env.config.max_steps):
        _, reward, _, _, info = env.step(rng.uniform(-1, 1, 6))
        distances.append(info["d_goal"])
        assert info["reward_goal"] == pytest.approx(-A1 * min(info["d_goal"], CAP))
        parts = [value for key, value in info.items() if key.startswith("reward_")]
        assert reward == pytest.approx(sum(parts))
        shaping += 0.99**t * info["reward_goal_shaping"]
    excess = np.maximum(np.array(distances) - CAP, 0.0)
    assert shaping == pytest.approx(A1 * (excess[0] - 0.99**100 * excess[-1]))
    # Each episode starts the shaping afresh from its own start.
    _, info = env.reset(seed=4)
    _, _, _, _, info = env.step(np.zeros(6))
    assert abs(info["reward_goal_shaping"]) < A1 * 0.02 * info["d_goal"] + 1e-3


def test_runs_with_the_cap_have_their_own_folder_and_say_so():
    env = EnvConfig(reward=capped(legibility_progress_weight=150.0, legibility_progress_rule="arc"))
    assert run_kind(env) == "legible-progress-arc-goal-cap"
    assert default_run_dir(env, 1, demos=True).parts[-2:] == ("sac-legible-arc-capped-demos", "seed1")
    assert "goal term capped at 2 cm" in describe_training(env)
    # A config.json written before the option existed reads back as Eq. 1's goal term.
    recorded = json.loads(json.dumps(jsonable(asdict(EnvConfig()))))
    del recorded["reward"]["goal_distance_cap"], recorded["reward"]["shaping_discount"]
    assert EnvConfig.from_dict(recorded).reward.goal_distance_cap is None


def test_train_sac_cli_matches_the_shaping_discount_to_gamma(tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["train", "sac", "--steps", "300", "--eval-every", "150", "--eval-episodes", "2",
                                      "--gamma", "0.99", "--goal-distance-cap", "0.02", "--out", str(out)])
    assert result.exit_code == 0, result.output
    recorded = json.loads((out / "config.json").read_text())
    assert recorded["env"]["reward"]["goal_distance_cap"] == 0.02
    assert recorded["env"]["reward"]["shaping_discount"] == 0.99
    bad = CliRunner().invoke(app, ["train", "sac", "--steps", "10", "--goal-distance-cap", "0", "--out", str(tmp_path / "b")])
    assert bad.exit_code == 2 and "goal_distance_cap" in bad.output


def test_the_shaping_weight_scales_the_pull_and_keeps_the_telescoped_sum_a_function_of_the_ends():
    """k = goal_shaping_weight multiplies the shaping: k * a1 per metre of approach, and the
    discounted sum over a slow and a fast approach is k * a1 * (d_0 - c) for both, so which path
    is best does not change while the pull is k times harder."""
    gamma, k = 0.99, 10.0
    strong = capped(goal_shaping_weight=k)
    one = reward_from_quantities(0.30, 0.5, 0.0, 0.1, strong, previous_d_goal=0.35)
    assert one["reward_goal_shaping"] == pytest.approx(k * A1 * ((0.35 - CAP) - 0.99 * (0.30 - CAP)))
    assert one["reward_goal"] == pytest.approx(-A1 * CAP), "the per-step cost does not scale"
    for steps in (15, 25):
        path = np.concatenate([np.linspace(0.40, 0.005, steps + 1), np.full(100 - steps, 0.005)])
        assert _goal_returns(path, strong, gamma)[1] == pytest.approx(k * A1 * (0.40 - CAP))
    with pytest.raises(ValueError, match="needs goal_distance_cap"):
        RewardConfig(goal_shaping_weight=k)
    with pytest.raises(ValueError, match="positive"):
        capped(goal_shaping_weight=0.0)


def test_a_run_with_a_stronger_pull_has_its_own_folder_and_says_so():
    reward = capped(goal_shaping_weight=10.0, path_length_weight=15.0, legibility_progress_weight=150.0,
                    legibility_progress_rule="arc")
    env = EnvConfig(reward=reward)
    assert default_run_dir(env, 0, demos=True).parts[-2:] == ("sac-legible-arc-capped-pull-path-demos", "seed0")
    assert "shaped x10, path cost 15/m" in describe_training(env)
    # k = 1 keeps the kind the capped runs had
    assert run_kind(EnvConfig(reward=capped(legibility_progress_weight=150.0, legibility_progress_rule="arc"))) \
        == "legible-progress-arc-goal-cap"
