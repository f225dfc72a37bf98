"""How much a reward charges the expert's slower, more legible geometry against a policy's own path.

For the first ``--scenes`` side (or top) demonstrations of a library, the recording is replayed in
``LegibleReach-v1`` as SAC is shown it (``planners.sac_demos.track_demonstration``: toppra at 0.8
of the arm's limits, then followed with torque actions), and a policy (by default the shipped
``sac-arc-demos``) is rolled out on the same scene. Both action sequences are then stepped again
under each reward variant, and the script prints the mean return per variant, undiscounted and
discounted from the first step with ``--gamma`` (what SAC maximises), with its terms, and the
replay's lead over the policy. A reward under which the policy's return beats the replay's pays
the policy to stay off the expert's path (docs/planners.md, "A goal term that does not charge by
the second").

Variants: Eq. 1 with the ``arc`` progress term (W = 150: ``sac-arc``'s reward), and the same with
the goal term capped at each of ``--caps`` (2 cm and 1 cm by default; ``RewardConfig.goal_distance_cap``,
shaped with ``--gamma``), and capped at the first of them with a cost of ``--path-weight`` per
metre the tool tip travels (``RewardConfig.path_length_weight``). ``--also FILE`` rolls out one more
policy or checkpoint (``config.json`` beside it) on the same scenes, e.g. a run whose policy
learned to wander: under the ``arc`` rule the progress s / (s + d_goal) grows with the path
travelled s, so without Eq. 1's cost per step a long wander where the observer leans towards the
goal is paid as progress (docs/planners.md).

    .venv/bin/python bench/bench_reward_time_pressure.py [--view side] [--scenes 12] [--gamma 0.99]
        [--also data/sac-legible-arc-capped-demos/seed0/checkpoint.zip] [--path-weight 15] [--caps 0.02,0.05]
        [--weight 300 --policy data/sac-legible-arc-w300-demos/seed0/policy.zip]
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402


def main() -> None:
    from planners.demos import DemoLibrary
    from planners.sac import load_policy
    from planners.sac_demos import track_demonstration
    from planners.sac_variants import ARC_DEMOS_POLICY
    from robot.env import EnvConfig, LegibleReachEnv
    from robot.reward import RewardConfig

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--view", default="side", choices=("side", "top"))
    parser.add_argument("--scenes", type=int, default=12, help="demonstrations (scenes) of the view")
    parser.add_argument("--gamma", type=float, default=0.99, help="discount of the returns and of the shaping")
    parser.add_argument("--demos", default="data/demos-views", help="demonstration library")
    parser.add_argument("--policy", default=str(ARC_DEMOS_POLICY), help="SAC policy to compare with")
    parser.add_argument("--also", help="one more policy or checkpoint to roll out on the same scenes")
    parser.add_argument("--path-weight", type=float, default=15.0, help="cost per metre travelled, 1/m")
    parser.add_argument("--shaping-weight", type=float, default=1.0, help="k of the capped variants' shaping")
    parser.add_argument("--caps", default="0.02,0.01", help="goal-distance caps to compare, metres, comma-separated")
    parser.add_argument("--weight", type=float, default=150.0, help="W of the arc progress term (sac-arc: 150)")
    args = parser.parse_args()

    base = RewardConfig(legibility_progress_weight=args.weight, legibility_progress_rule="arc")
    caps = [float(cap) for cap in args.caps.split(",")]
    variants = {f"Eq. 1 + arc {args.weight:g}": base}
    variants.update({f"goal capped {cap * 100:g} cm": replace(base, goal_distance_cap=cap, shaping_discount=args.gamma,
                                                                  goal_shaping_weight=args.shaping_weight)
                     for cap in caps})
    variants[f"capped {caps[0] * 100:g} cm + path {args.path_weight:g}/m"] = replace(
        base, goal_distance_cap=caps[0], shaping_discount=args.gamma, goal_shaping_weight=args.shaping_weight,
        path_length_weight=args.path_weight)
    library = DemoLibrary.load(args.demos)
    demos = [d for d in library.all() if d.scenario.viewpoint.label == args.view][: args.scenes]
    actors = {"policy": load_policy(args.policy)}
    if args.also:
        actors["also"] = load_policy(args.also)
    discounts = args.gamma ** np.arange(EnvConfig().max_steps)

    def returns(actions, scenario, qpos, reward):
        env = LegibleReachEnv(EnvConfig(reward=reward))
        env.reset(options={"scenario": scenario, "qpos": qpos})
        rewards, terms = [], {}
        for action in actions:
            *_, info = env.step(action)
            rewards.append(info["reward"])
            for key, value in info.items():
                if key.startswith("reward_"):
                    terms[key[7:]] = terms.get(key[7:], 0.0) + value
        per_step = np.array(rewards)
        return float(per_step.sum()), float(per_step @ discounts[: len(per_step)]), terms

    def rollout_actions(model, scenario):
        env = LegibleReachEnv(EnvConfig(reward=base))
        obs, _ = env.reset(options={"scenario": scenario})
        start, actions = env.data.qpos[:6].copy(), []
        for _ in range(env.config.max_steps):
            action, _ = model.predict(obs, deterministic=True)
            actions.append(action)
            obs, *_ = env.step(action)
        return start, actions

    who_all = ("replay", *actors)
    results: dict[str, dict[str, list]] = {name: {who: [] for who in who_all} for name in variants}
    for demo in demos:
        replay = track_demonstration(demo, EnvConfig(reward=base))
        runs = {"replay": (replay.observations[0][:6], replay.actions)}
        runs.update({who: rollout_actions(model, demo.scenario) for who, model in actors.items()})
        for name, reward in variants.items():
            for who, (start, actions) in runs.items():
                results[name][who].append(returns(actions, demo.scenario, start, reward))

    print(f"{len(demos)} {args.view} scenes, gamma {args.gamma}; policy {args.policy}; also {args.also}")
    for name in variants:
        lead = []
        for who in who_all:
            rows = results[name][who]
            total, discounted = np.mean([r[0] for r in rows]), np.mean([r[1] for r in rows])
            lead.append(discounted)
            terms = ", ".join(f"{k} {np.mean([r[2][k] for r in rows]):+.2f}" for k in rows[0][2])
            print(f"  {name:18s} {who:7s} return {total:+7.2f}  discounted {discounted:+7.2f}  ({terms})")
        print(f"  {name:18s} replay's discounted lead over the policy: {lead[0] - lead[1]:+.2f}"
              + (f", over the other: {lead[0] - lead[2]:+.2f}" if args.also else ""))


if __name__ == "__main__":
    main()
