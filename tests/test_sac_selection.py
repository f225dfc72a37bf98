"""The training-time evaluation's legibility figure and the policy kept by it
(``planners.sac_selection``): the same figure ``legible evaluate`` reports, the same success and
return as the episode loop the curves were measured with before, and a selection that ranks only
evaluations precise enough to count."""

import csv
import json
import math

import numpy as np
import pytest

from planners.curves import load_curves
from planners.evaluate import EvaluationConfig, episode_metrics
from planners.sac import CURVE_COLUMNS, DEFAULT_POLICY, SACConfig, load_policy, policy_env_config, train_sac
from planners.sac_selection import (
    BEST,
    BEST_LEGIBLE,
    EVAL_SEED_BASE,
    evaluate_policy_success,
    keep_if_best,
    legible_selection_key,
    read_best,
)
from robot.env import LegibleReachEnv
from robot.rollout import rollout


@pytest.fixture(scope="module")
def shipped():
    """The shipped `sac` policy (Eq. 1, v1: it reaches the goal) and an env of its dynamics."""
    return load_policy(DEFAULT_POLICY), LegibleReachEnv(policy_env_config(DEFAULT_POLICY))


def _episode_loop(model, env, episodes):
    """The training-time evaluation as it was measured up to session 14."""
    returns, success, success10, final = [], [], [], []
    for i in range(episodes):
        obs, info = env.reset(seed=EVAL_SEED_BASE + i)
        total, reached, reached10 = 0.0, False, False
        for _ in range(env.config.max_steps):
            obs, reward, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            total += reward
            reached |= info["is_success"]
            reached10 |= info["is_success_10cm"]
            if terminated or truncated:
                break
        returns.append(total)
        success.append(reached)
        success10.append(reached10)
        final.append(info["d_goal"])
    return {"mean_return": float(np.mean(returns)), "success_rate": float(np.mean(success)),
            "success_rate_10cm": float(np.mean(success10)), "median_final_distance": float(np.median(final))}


class _Hover:
    """The shipped policy until its first arrival within 2 cm, then a push away from the goal:
    success counts the episode (it arrived once) though it ends 10+ cm off."""

    def __init__(self, model, env):
        self.model, self.env, self.arrived = model, env, False

    def predict(self, obs, deterministic=True):
        if np.linalg.norm(obs[25:28]) <= 0.02:
            self.arrived = True
        if self.arrived:
            return np.full(6, 0.6, dtype=np.float32), None
        return self.model.predict(obs, deterministic=deterministic)


def test_the_curves_figures_are_measured_as_before(shipped):
    model, env = shipped
    stats = evaluate_policy_success(model, env, episodes=4)
    before = _episode_loop(model, env, 4)
    for key, value in before.items():
        assert stats[key] == pytest.approx(value, abs=1e-9), key
    assert stats["success_rate"] == 1.0


def test_success_is_arriving_once_and_the_final_distance_is_the_last_one(shipped):
    model, env = shipped
    hover = _Hover(model, env)
    stats = evaluate_policy_success(hover, env, episodes=1)
    hover.arrived = False
    before = _episode_loop(hover, env, 1)
    assert stats["success_rate"] == before["success_rate"] == 1.0
    assert stats["median_final_distance"] == pytest.approx(before["median_final_distance"], abs=1e-9)
    assert stats["median_final_distance"] > 0.05


def test_the_legibility_column_is_what_legible_evaluate_reports_for_those_scenes(shipped):
    model, env = shipped
    stats = evaluate_policy_success(model, env, episodes=4)
    config = EvaluationConfig()
    by_view: dict[str, list[float]] = {}
    for i in range(4):
        env.reset(seed=EVAL_SEED_BASE + i)
        trajectory = rollout(env, lambda obs, _s: model.predict(obs, deterministic=True)[0], env.scenario, "sac")
        metrics = episode_metrics(trajectory, env.scenario.viewpoint, config)
        by_view.setdefault(env.scenario.viewpoint.name, []).append(metrics["legibility_to_goal_equal"])
    every = [v for values in by_view.values() for v in values]
    assert all(0.5 < v < 1.0 for v in every)  # it reaches, and leans towards the goal on the way
    assert stats["legibility_to_goal_equal"] == pytest.approx(np.mean(every), abs=1e-12)
    for view, values in by_view.items():
        assert stats[f"legibility_to_goal_equal_{view}"] == pytest.approx(np.mean(values), abs=1e-12)


def test_an_episode_that_never_arrives_has_no_legibility_to_goal():
    class Still:
        def predict(self, obs, deterministic=True):
            return np.zeros(6, dtype=np.float32), None

    stats = evaluate_policy_success(Still(), LegibleReachEnv(), episodes=2)
    assert stats["success_rate"] == 0.0
    assert math.isnan(stats["legibility_to_goal_equal"])


class _Saved:
    """A stand-in model whose save() writes which evaluation it was saved at."""

    def __init__(self):
        self.at = None

    def save(self, path):
        with open(path, "w") as f:
            f.write(str(self.at))


def test_the_most_legible_policy_is_chosen_only_among_precise_enough_evaluations(tmp_path):
    rows = [{"timesteps": 5, "success_rate": 0.90, "mean_return": 9.0, "legibility_to_goal_equal": 0.80},
            {"timesteps": 10, "success_rate": 0.95, "mean_return": 5.0, "legibility_to_goal_equal": 0.70},
            {"timesteps": 15, "success_rate": 1.00, "mean_return": 7.0, "legibility_to_goal_equal": 0.72},
            {"timesteps": 20, "success_rate": 1.00, "mean_return": 8.0, "legibility_to_goal_equal": 0.71},
            {"timesteps": 25, "success_rate": 1.00, "mean_return": 1.0, "legibility_to_goal_equal": math.nan}]
    model = _Saved()
    kept = {BEST: None, BEST_LEGIBLE: None}
    for row in rows:
        model.at = row["timesteps"]
        for selection in kept:
            kept[selection] = keep_if_best(model, tmp_path, row, kept[selection], selection)
    assert read_best(tmp_path, BEST_LEGIBLE)["timesteps"] == 15  # 0.80 is at 90%: not ranked
    assert (tmp_path / BEST_LEGIBLE.policy).read_text() == "15"
    assert read_best(tmp_path, BEST)["timesteps"] == 20  # success, then return
    assert legible_selection_key(rows[0]) is None and legible_selection_key(rows[4]) is None


def test_a_run_started_from_a_precise_policy_keeps_it_as_its_most_legible(tmp_path):
    """The callback writes ``best_legible_policy.zip``: a run started from the shipped `sac`
    policy at a learning rate too small to change it reaches 95% at once."""
    from dataclasses import replace

    config = replace(SACConfig(), eval_every=50, eval_episodes=2, checkpoint_every=100_000, resume_refill=50,
                     learning_rate=1e-9)
    out = tmp_path / "seed0"
    train_sac(seed=0, steps=200_100, out_dir=out, config=config, start_from=DEFAULT_POLICY.parent, progress_bar=False)
    record = read_best(out, BEST_LEGIBLE)
    assert record is not None and record["timesteps"] == 200_100 and record["success_rate"] == 1.0
    assert 0.5 < record["legibility_to_goal_equal"] < 1.0
    assert load_policy(out / BEST_LEGIBLE.policy).num_timesteps == 200_100
    json.loads((out / BEST_LEGIBLE.record).read_text(), parse_constant=lambda name: pytest.fail(f"{name} in JSON"))


def test_a_run_keeps_its_most_legible_evaluation_and_old_curves_still_load(tmp_path):
    """A tiny run writes the legibility columns and both selections' records (strict JSON: no
    figure is null, not NaN); a curve written before the columns existed loads without them, and
    one whose earlier rows predate them (a resumed run) has NaN there."""
    config = SACConfig(learning_starts=50, eval_every=50, eval_episodes=2, checkpoint_every=100,
                       batch_size=32, buffer_size=10_000, net_arch=(32, 32))
    out = tmp_path / "seed0"
    train_sac(seed=0, steps=100, out_dir=out, config=config, progress_bar=False)
    header = next(csv.reader((out / "curve.csv").open()))
    assert header == CURVE_COLUMNS
    assert "legibility_to_goal_equal_side" in header
    assert math.isnan(read_best(out, BEST)["legibility_to_goal_equal"])  # it never arrives
    assert "NaN" not in (out / BEST.record).read_text()
    # A policy this young does not reach 95%, so nothing is ranked by legibility yet.
    assert read_best(out, BEST_LEGIBLE) is None

    before = tmp_path / "before" / "seed0"
    before.mkdir(parents=True)
    (before / "curve.csv").write_text(",".join(CURVE_COLUMNS[:8]) + "\n5000,1,1,0.5,1,0.03,0.5,0.5\n")
    assert "legibility_to_goal_equal" not in load_curves(tmp_path / "before")["seed0"][0]

    old = tmp_path / "old" / "seed0"
    old.mkdir(parents=True)
    with (old / "curve.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CURVE_COLUMNS)
        writer.writeheader()
        writer.writerow({"timesteps": 5000, "wall_minutes": 1, "mean_return": 1, "success_rate": 0.5,
                         "success_rate_10cm": 1, "median_final_distance": 0.03, "success_rate_side": 0.5,
                         "success_rate_top": 0.5})
    rows = load_curves(tmp_path / "old")["seed0"]
    assert rows[0]["success_rate"] == 0.5 and math.isnan(rows[0]["legibility_to_goal_equal"])
    json.dumps(rows)  # plain floats
