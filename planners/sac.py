"""Soft actor-critic on ``LegibleReach-v1`` (paper Table I), and the SAC and RL-Mix planners.

``train_sac`` trains with stable-baselines3, evaluates on fixed held-out scenarios every
``eval_every`` steps (success within 2 cm and within 10 cm, return, per viewpoint) into a
learning-curve CSV, checkpoints the model and its replay buffer (``planners.replay_store``:
compact, committed with the checkpoint) so that an interrupted run resumes where it stopped,
and keeps the policies of its best evaluations (``planners.sac_selection``: ``best_policy.zip``
by success then return, ``best_legible_policy.zip`` by legibility to goal among the evaluations
that reach 95%; model selection on the training-time scenes, which the held-out scenes of
``legible evaluate`` never meet).

RL-Mix is the same policy told the other viewpoint (side <-> top) while the motion is judged,
and filmed, from the true one. The planners of the runs beyond the paper (other rewards,
demonstrations, continuous viewpoints) are in ``planners.sac_variants``.
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from planners.sac_checkpoint import (  # noqa: F401 (refill_replay_buffer: where callers have found it)
    LEGACY_REPLAY_BUFFER,
    REPLAY_BUFFER,
    keep_curve_rows,
    refill_replay_buffer,
    restore_replay_buffer,
    save_checkpoint,
)
from planners.sac_runs import (  # noqa: F401 (RUN_FOLDERS, RUN_CONFIG, ...: where callers have found them)
    DATA,
    DEMOS_SUFFIX,
    RUN_CONFIG,
    RUN_FOLDERS,
    TRAINING_KEYS,
    RunFolderError,
    check_run_folder,
    check_start_from,
    default_run_dir,
    recorded_env,
    recorded_settings,
    run_env_config,
)
from planners.sac_selection import (  # noqa: F401 (EVAL_SEED_BASE, selection_key: where callers have found them)
    BEST,
    BEST_LEGIBLE,
    EVAL_SEED_BASE,
    SELECTIONS,
    evaluate_policy_success,
    keep_if_best,
    read_best,
    selection_files,
    selection_key,
)
from robot.env import EnvConfig, LegibleReachEnv
from robot.files import jsonable
from robot.rollout import rollout
from robot.scenario import Scenario
from robot.trajectory import Trajectory
from robot.viewpoint import Viewpoint, has_opposite, opposite

DEFAULT_POLICY = DATA / RUN_FOLDERS["v1"] / "seed0" / "policy.zip"
BEST_POLICY, BEST_RECORD = BEST.policy, BEST.record  # the best evaluation's policy and its figures
CURVE_COLUMNS = ["timesteps", "wall_minutes", "mean_return", "success_rate", "success_rate_10cm",
                 "median_final_distance", "success_rate_side", "success_rate_top",
                 # since session 15 (an older run's rows have none: '' in its curve.csv)
                 "legibility_to_goal_equal", "legibility_to_goal_equal_side", "legibility_to_goal_equal_top"]


@dataclass(frozen=True)
class SACConfig:
    """Paper Table I, plus the stable-baselines3 settings the paper leaves at their defaults."""

    buffer_size: int = 1_000_000
    batch_size: int = 256
    gamma: float = 0.95
    learning_rate: float = 3e-3
    net_arch: tuple[int, ...] = (256, 256)
    tau: float = 0.005
    learning_starts: int = 1_000
    train_freq: int = 1
    gradient_steps: int = 1
    ent_coef: str = "auto"
    torch_threads: int = 1  # one core per seed: run seeds side by side instead
    eval_every: int = 5_000
    eval_episodes: int = 20
    checkpoint_every: int = 10_000
    # A resume without the run's replay buffer (it is not shipped) first refills one with this
    # many steps of the trained policy's own (stochastic) actions, counted as training steps.
    resume_refill: int = 10_000
    # A demonstration library (``planners.demos``) replayed into the env's own transitions and
    # sampled as ``demo_fraction`` of every batch (``planners.sac_demos``); None = none (Table I).
    demonstrations: str | None = None
    demo_fraction: float = 0.5
    demo_viewpoints: tuple[str, ...] | None = ("side", "top")  # None: every demonstration in the library
    env: EnvConfig = field(default_factory=EnvConfig)

    def __post_init__(self) -> None:
        if not 0.0 <= self.demo_fraction < 1.0:
            raise ValueError(f"demo_fraction must lie in [0, 1), got {self.demo_fraction}")
        reward = self.env.reward
        if reward.discounts_with_learner and not math.isclose(reward.shaping_discount, self.gamma):
            # Only the learner's own discount makes the shaping's sum telescope, or is undone by
            # paying step k at shaping_discount^-k (robot.reward).
            user = ("the capped goal term's shaping" if reward.goal_distance_cap is not None
                    else "the progress term's discount compensation")
            raise ValueError(f"{user} uses shaping_discount ({reward.shaping_discount}); it must equal "
                             f"gamma ({self.gamma})")


def _configure_torch(threads: int) -> None:
    import torch

    torch.set_num_threads(threads)


def _make_callback(config: SACConfig, out_dir: Path, buffer_path: Path, curve_path: Path, started_at: float,
                   wall_offset: float):
    from stable_baselines3.common.callbacks import BaseCallback

    class EvalAndCheckpoint(BaseCallback):
        """Learning curve rows every ``eval_every`` steps, the best of them kept by each of
        ``SELECTIONS``; checkpoint every ``checkpoint_every``."""

        def __init__(self):
            super().__init__()
            self.eval_env = LegibleReachEnv(config.env)
            self.kept = {selection: read_best(out_dir, selection) for selection in SELECTIONS}

        def _on_step(self) -> bool:
            t = self.num_timesteps
            if t % config.eval_every == 0:
                stats = evaluate_policy_success(self.model, self.eval_env, config.eval_episodes)
                minutes = wall_offset + (time.time() - started_at) / 60
                row = {"timesteps": t, "wall_minutes": round(minutes, 2), **stats}
                new = not curve_path.exists()
                with curve_path.open("a", newline="") as f:
                    writer = csv.DictWriter(f, fieldnames=CURVE_COLUMNS)
                    if new:
                        writer.writeheader()
                    writer.writerow(row)
                for selection, kept in self.kept.items():
                    self.kept[selection] = keep_if_best(self.model, out_dir, row, kept, selection)
                print(f"[sac] {t:>7} steps  {minutes:6.1f} min  return {stats['mean_return']:8.1f}  "
                      f"success {stats['success_rate']:.2f} (10 cm {stats['success_rate_10cm']:.2f})  "
                      f"median final {100 * stats['median_final_distance']:.1f} cm  "
                      f"legibility to goal {stats['legibility_to_goal_equal']:.3f}", flush=True)
            if t % config.checkpoint_every == 0:
                save_checkpoint(self.model, out_dir, buffer_path)
            return True

    return EvalAndCheckpoint()


def train_sac(seed: int = 0, steps: int = 200_000, out_dir: str | Path | None = None, resume: bool = False,
              config: SACConfig = SACConfig(), progress_bar: bool = True, start_from: str | Path | None = None) -> Path:
    """Train SAC for ``steps`` environment steps in total (a resumed run continues to that
    total). Writes ``policy.zip`` (final), ``checkpoint.zip``, ``curve.csv``, ``config.json`` and
    the policies of the best training-time evaluations with their records (``best_policy.zip`` and
    ``best.json``, ``best_legible_policy.zip`` and ``best_legible.json``: ``planners.sac_selection``)
    into ``out_dir`` (default ``default_run_dir``: data/sac-v1/seedN for Eq. 1 on v1, a
    ``-demos`` folder beside it with ``config.demonstrations``); returns the policy path.
    Raises ``RunFolderError`` (before anything is written) when ``out_dir`` holds a run trained on
    another env.

    ``start_from`` (a run folder) begins a new run in ``out_dir`` from that run's checkpoint and
    replay buffer, with ``config``'s learner settings: the same networks and data, but, say, a
    lower learning rate for the last stretch, a longer discount, another weight or rule of the
    reward's legibility and precision terms, a focus on some scenes, or another demonstration
    library (``planners.sac_runs.START_FROM_KEYS`` and the fields beside it). The step count goes
    on from the checkpoint's, the learning curve starts with the source's rows up to it, and
    ``config.json`` records where the run began (``started_from``); a ``resume`` of it later goes
    on from its own checkpoint."""
    import json

    from stable_baselines3 import SAC
    from stable_baselines3.common.monitor import Monitor

    _configure_torch(config.torch_threads)
    if config.demonstrations:  # a missing or corrupt library fails before anything is written
        from planners.demos import DemoLibrary

        DemoLibrary.load(config.demonstrations)
    if start_from is not None and out_dir is None:
        raise RunFolderError("--start-from needs --out: a folder of the new run's own (the default folder may "
                             "hold another run of this kind)")
    out_dir = Path(out_dir) if out_dir else default_run_dir(config.env, seed, demos=bool(config.demonstrations))
    check_run_folder(config.env, out_dir, resume, {key: getattr(config, key) for key in TRAINING_KEYS})
    source, reward_changes, demos_changed_from = check_start_from(start_from, out_dir, resume, config) \
        if start_from is not None else (None, [], None)
    out_dir.mkdir(parents=True, exist_ok=True)
    buffer_path = out_dir / REPLAY_BUFFER  # compact (planners.replay_store): shipped with the checkpoint
    curve_path = out_dir / "curve.csv"
    env = Monitor(LegibleReachEnv(config.env))
    env.reset(seed=seed)
    wall_offset = 0.0
    if resume or source is not None:
        origin = out_dir if resume else source
        assert origin is not None
        checkpoint = origin / "checkpoint.zip"
        if not checkpoint.exists():
            raise FileNotFoundError(f"no checkpoint to resume at {checkpoint}; train without --resume first")
        # The learning rate and discount are this run's (a started-from run may change them): SB3
        # rebuilds its schedule from the rate on load and sets the optimisers' rate from the
        # schedule every update; its critic targets read gamma every update.
        try:
            model = SAC.load(checkpoint, env=env, device="cpu", **_demo_buffer(config),
                             custom_objects={"learning_rate": config.learning_rate, "gamma": config.gamma})
        except Exception as err:  # a truncated or foreign zip: nothing in out_dir has been touched
            raise RunFolderError(f"cannot load {checkpoint} ({type(err).__name__}: {err})") from err
        at_checkpoint = int(model.num_timesteps)  # a refill below counts its steps on top
        if source is not None:  # out_dir's own files belong to whatever ran there before
            for stale in (*(out_dir / name for name in (*selection_files(), "checkpoint.zip", "policy.zip",
                                                          LEGACY_REPLAY_BUFFER)), buffer_path, curve_path):
                stale.unlink(missing_ok=True)
        taken = restore_replay_buffer(model, origin, config.resume_refill)
        if reward_changes and taken:
            # The source's transitions were paid under its own reward: pay them again under this one.
            from planners.reward_relabel import relabel_buffer

            recorded = recorded_env(origin)
            assert recorded is not None  # check_start_from has read it
            relabelled = relabel_buffer(model.replay_buffer, recorded, config.env)
            print(f"[sac] {', '.join(reward_changes)} differs from {origin}'s: the rewards of its "
                  f"{len(relabelled.rewards)} buffered transitions ({relabelled.episodes} episodes) paid again "
                  f"under this run's (its own reproduced within {relabelled.largest_difference:.1g}; mean change "
                  f"{relabelled.mean_change:+.3f} a step)", flush=True)
        wall_offset = keep_curve_rows(origin / "curve.csv", curve_path, at_checkpoint, CURVE_COLUMNS)
        remaining = max(0, steps - model.num_timesteps)
        began = f"resuming seed {seed}" if resume else f"starting seed {seed} from {origin}"
        print(f"[sac] {began} at {at_checkpoint} steps; {remaining} to go"
              + (f" after {model.num_timesteps - at_checkpoint} refilled" if model.num_timesteps > at_checkpoint else ""))
        if source is not None:  # the new folder resumes on its own from here on
            save_checkpoint(model, out_dir, buffer_path)
        for selection in SELECTIONS:
            best = read_best(out_dir, selection)
            if best is not None and int(best["timesteps"]) > at_checkpoint:
                # Kept after the checkpoint the run goes on from: its rank is no longer this run's.
                for name in (selection.policy, selection.record):
                    (out_dir / name).unlink()
    else:
        for stale in (curve_path, *(out_dir / name for name in selection_files())):
            stale.unlink(missing_ok=True)
        model = SAC(
            "MlpPolicy", env, buffer_size=config.buffer_size, batch_size=config.batch_size, gamma=config.gamma,
            learning_rate=config.learning_rate, tau=config.tau, learning_starts=config.learning_starts,
            train_freq=config.train_freq, gradient_steps=config.gradient_steps, ent_coef=config.ent_coef,
            policy_kwargs={"net_arch": list(config.net_arch)}, seed=seed, device="cpu", verbose=0,
            **_demo_buffer(config),
        )
        remaining = steps
    if config.demonstrations and getattr(model.replay_buffer, "demos", None) is None:
        from planners.sac_demos import show_demonstrations

        show_demonstrations(model, config.demonstrations, config.env, config.demo_viewpoints)
    # The run's own log folder: SB3 otherwise makes an empty SB3-<timestamp> folder in the
    # system temp directory on every learn(); its progress CSV is useful here.
    from stable_baselines3.common.logger import configure as configure_logger

    # SB3 rewrites progress.csv from the top: a resumed run logs into a folder of its own.
    continuing = resume or source is not None
    log_dir = out_dir / "sb3_log" / (f"from-{model.num_timesteps}" if continuing else "")
    model.set_logger(configure_logger(str(log_dir), ["csv"]))
    record = {"seed": seed, "steps": steps, **jsonable(asdict(config))}
    if source is not None:
        record["started_from"] = {"folder": str(source), "timesteps": at_checkpoint,
                                  **({"reward_changed": reward_changes} if reward_changes else {}),
                                  **({"demonstrations_changed": demos_changed_from} if demos_changed_from else {})}
    elif resume and "started_from" in (earlier := recorded_settings(out_dir)):
        record["started_from"] = earlier["started_from"]
    (out_dir / RUN_CONFIG).write_text(json.dumps(record, indent=2))
    callback = _make_callback(config, out_dir, buffer_path, curve_path, time.time(), wall_offset)
    model.learn(total_timesteps=remaining, callback=callback, reset_num_timesteps=not continuing,
                progress_bar=progress_bar)
    policy = out_dir / "policy.zip"
    model.save(out_dir / "policy.tmp.zip")
    (out_dir / "policy.tmp.zip").replace(policy)
    save_checkpoint(model, out_dir, buffer_path)
    print(f"[sac] wrote {policy} and {curve_path}")
    return policy


def _demo_buffer(config: SACConfig) -> dict:
    """SAC's replay-buffer arguments for a run that learns from demonstrations ({} otherwise)."""
    if not config.demonstrations:
        return {}
    from planners.sac_demos import DemoMixReplayBuffer

    return {"replay_buffer_class": DemoMixReplayBuffer, "replay_buffer_kwargs": {"demo_fraction": config.demo_fraction}}


# ---------------------------------------------------------------------- planners
TRAIN_HINT = "legible train sac --seed 0"


def load_policy(path: str | Path = DEFAULT_POLICY, train_hint: str = TRAIN_HINT):
    from stable_baselines3 import SAC

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"SAC policy {path} is missing; train one with `{train_hint}`")
    try:
        return SAC.load(path, device="cpu")
    except Exception as err:  # a truncated or foreign zip
        raise ValueError(f"SAC policy {path} is corrupt ({err}); retrain with `{train_hint}`") from err


def policy_env_config(policy_path: str | Path) -> EnvConfig:
    """The env a policy was trained in, read from the ``config.json`` that ``train_sac`` writes
    beside it, so that a policy always runs on the dynamics it learned."""
    return run_env_config(Path(policy_path).parent)


def tell_viewpoint(observation: np.ndarray, viewpoint: Viewpoint) -> np.ndarray:
    """The observation as if the observer stood at ``viewpoint`` (indices of robot.env)."""
    obs = observation.copy()
    tip, distraction = obs[12:15], obs[22:25]
    obs[31:33] = viewpoint.project(distraction) - viewpoint.project(tip)
    obs[33:36] = viewpoint.encoding()
    return obs


class SACPlanner:
    """Closed-loop rollout of the trained SAC policy (torque control)."""

    name = "sac"
    default_policy = DEFAULT_POLICY
    train_hint = TRAIN_HINT

    @classmethod
    def artefacts(cls) -> tuple[Path, ...]:
        """The policy and its run's config.json (the dynamics it runs on, ``policy_env_config``)."""
        return (cls.default_policy, cls.default_policy.parent / RUN_CONFIG)

    def __init__(self, policy_path: str | Path | None = None, env_config: EnvConfig | None = None):
        _configure_torch(1)
        policy_path = policy_path or self.default_policy
        self.model = load_policy(policy_path, self.train_hint)
        self.policy_path = Path(policy_path)  # what its motions come from (planners.base.policy_of)
        self.env = LegibleReachEnv(env_config or policy_env_config(policy_path))

    def _told(self, scenario: Scenario) -> Viewpoint:
        return scenario.viewpoint

    def plan(self, scenario: Scenario, on_step=None) -> Trajectory:
        told = self._told(scenario)

        def policy(obs: np.ndarray, _step: int) -> np.ndarray:
            action, _ = self.model.predict(tell_viewpoint(obs, told), deterministic=True)
            return action

        return rollout(self.env, policy, scenario, self.name, on_step=on_step,
                       metadata={"told_viewpoint": told.label})


class RLMixPlanner(SACPlanner):
    """The ablation: the SAC policy is told the other viewpoint (side <-> top)."""

    name = "rlmix"

    # Only the presets have an opposite to be told.
    supports = staticmethod(has_opposite)

    def _told(self, scenario: Scenario) -> Viewpoint:
        return opposite(scenario.viewpoint)
