"""Where SAC training runs live and what each was trained on.

A run is a folder ``data/<RUN_FOLDERS[kind]>/seedN`` holding ``policy.zip``, ``checkpoint.zip``,
``curve.csv`` and ``config.json`` (``planners.sac.train_sac``). The kind is which reward terms are
on (and how the progress term pays), which dynamics, which viewpoint sampling: runs of different
kinds never share a folder. Two weights of one term share a kind, so ``check_run_folder`` stops a
training from resuming or overwriting a run that learned on another env.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

from robot.env import EnvConfig
from robot.files import tuples_from_json
from robot.paths import shipped

DATA = shipped("data")
# Eq. 1 on LegibleReach-v1 (the paper's `sac` within the real arm's limits), on v0 (the motor
# model only: the earlier sessions' shipped runs), with the per-step legibility term, with the
# progress term under each of its rules (``robot.reward.PROGRESS_RULES``), on continuous viewpoints
# (Eq. 1, and with the progress term under the score rule); "-goal-cap": with the capped, shaped
# goal term (``RewardConfig.goal_distance_cap``; "-goal-cap-pull" with its shaping scaled,
# ``goal_shaping_weight``); "-path": with the cost per metre of path
# (``RewardConfig.path_length_weight``); "-precision": with the bonus for holding the tool tip on the
# goal (``RewardConfig.goal_precision_weight``; "-closest" paid once per new closest approach,
# "-final" over the episode's last second); "-v2": on LegibleReach-v2 (the time observed).
RUN_FOLDERS = {"v1": "sac-v1", "v0": "sac", "v2": "sac-v2", "legible": "sac-legible", "legible-progress": "sac-legible-progress",
               "legible-progress-trapezoid": "sac-legible-trapezoid", "legible-progress-score": "sac-legible-score",
               "legible-progress-arc": "sac-legible-arc", "legible-progress-arc-approach": "sac-legible-arc-approach",
               "legible-progress-arc-precision": "sac-legible-arc-precision",
               "legible-progress-arc-closest": "sac-legible-arc-closest",
               "legible-progress-arc-goal-cap": "sac-legible-arc-capped",
               "legible-progress-arc-goal-cap-path": "sac-legible-arc-capped-path",
               "legible-progress-arc-goal-cap-pull-path": "sac-legible-arc-capped-pull-path",
               "continuous": "sac-continuous", "continuous-legible-progress-score": "sac-continuous-score"}
PAPER_GAMMA = 0.95  # Table I's discount
RUN_CONFIG = "config.json"  # in each run's folder: what it was trained with (train_sac)
# The env settings a policy's behaviour depends on; sampling and reward only shape training.
DYNAMICS_KEYS = ("version", "frame_skip", "max_steps", "gravity_compensation", "velocity_scale", "torque_scale",
                 "max_joint_speed", "start_qpos", "limits", "limit_margin")


class RunFolderError(ValueError):
    """A run folder that cannot be read, or that holds a run trained on another env."""


def run_kind(env: EnvConfig) -> str:
    """Which RUN_FOLDERS entry a run on ``env`` belongs to: the reward's kind, prefixed with
    "continuous" for continuous viewpoints (Eq. 1 there is plain "continuous", on v1). Raises
    ``RunFolderError`` for a combination that has no folder of its own: give it an ``--out``."""
    if env.reward.legibility_progress_weight:
        rule = env.reward.legibility_progress_rule
        kind = "legible-progress" if rule == "end" else f"legible-progress-{rule}"
    elif env.reward.legibility_weight:
        kind = "legible"
    else:
        kind = env.version
    if env.reward.goal_distance_cap is not None:
        kind += "-goal-cap" if env.reward.goal_shaping_weight == 1.0 else "-goal-cap-pull"
    if env.reward.path_length_weight:
        kind += "-path"
    if env.reward.progress_discount_compensation:
        kind += "-undiscounted"
    if env.reward.goal_precision_weight:
        rule = env.reward.goal_precision_rule
        kind += "-precision" if rule == "hold" else f"-{rule}"
    if env.version == "v2" and kind != "v2":
        kind += "-v2"
    if env.sampling.viewpoint_range is not None:
        kind = "continuous" if kind == "v1" else f"continuous-{kind}"
    if kind not in RUN_FOLDERS:
        raise RunFolderError(f"runs with {describe_training(env)} on {env.env_id} have no default folder; "
                             "give one with --out")
    return kind


def describe_training(env: EnvConfig, settings: dict[str, Any] | None = None) -> str:
    """What a run on ``env`` was rewarded for and shown, in words (figure titles, reports); with
    the run's ``settings`` (its config.json, ``recorded_settings``) also the demonstrations it
    learned from and a discount other than Table I's 0.95."""
    reward = env.reward
    words = "Eq. 1"
    if reward.legibility_weight:
        words += f" + legibility term {reward.legibility_weight:g}"
    if reward.legibility_progress_weight:
        words += f" + progress legibility term {reward.legibility_progress_weight:g} ({reward.legibility_progress_rule} rule)"
    if reward.goal_distance_cap is not None:
        words += f", goal term capped at {reward.goal_distance_cap * 100:g} cm and shaped"
        if reward.goal_shaping_weight != 1.0:
            words += f" x{reward.goal_shaping_weight:g}"
    if reward.path_length_weight:
        words += f", path cost {reward.path_length_weight:g}/m"
    if reward.progress_discount_compensation:
        words += ", progress term undiscounted"
        if reward.progress_compensation_steps is not None:
            words += f" over its first {reward.progress_compensation_steps} steps"
    sampling = env.sampling
    if sampling.focus_fraction:
        low, high = sampling.focus_goal_x
        words += (f", goal x drawn from {low:g}-{high:g} m in {100 * sampling.focus_fraction:g}% of "
                  f"{'/'.join(sampling.focus_viewpoints)} scenes")
    if reward.goal_precision_weight:
        words += (f", precision bonus {reward.goal_precision_weight:g} within "
                  f"{reward.goal_precision_radius * 100:g} cm")
        if reward.goal_precision_rule != "hold":
            words += f" ({reward.goal_precision_rule} rule)"
    if env.sampling.viewpoint_range is not None:
        words += ", continuous viewpoints"
    settings = settings or {}
    if settings.get("gamma", PAPER_GAMMA) != PAPER_GAMMA:
        words += f", gamma {settings['gamma']:g}"
    if settings.get("demonstrations"):
        every = "demo_viewpoints" in settings and settings["demo_viewpoints"] is None
        words += f", with demonstrations ({Path(settings['demonstrations']).name}{', every viewpoint' if every else ''})"
    return words


DEMOS_SUFFIX = "-demos"  # runs that also learned from the expert's demonstrations (planners.sac_demos)


def default_run_dir(env: EnvConfig, seed: int, demos: bool = False) -> Path:
    """data/<RUN_FOLDERS[kind]>/seedN (``-demos`` appended to the folder for a run shown the
    expert's demonstrations): runs of different kinds never share a folder."""
    return DATA / (RUN_FOLDERS[run_kind(env)] + (DEMOS_SUFFIX if demos else "")) / f"seed{seed}"


def recorded_env(run_dir: str | Path) -> EnvConfig | None:
    """The whole env a run was trained on, from its ``config.json`` (None when it has none); a
    config that names no ``version`` means ``LegibleReach-v0`` (``EnvConfig.from_dict``)."""
    return _read_env(Path(run_dir) / RUN_CONFIG)


def recorded_settings(run_dir: str | Path) -> dict[str, Any]:
    """A run's config.json as written (its SACConfig, seed and steps); {} when it has none or it
    cannot be read (``recorded_env`` says why)."""
    try:
        return dict(json.loads((Path(run_dir) / RUN_CONFIG).read_text()))
    except (OSError, ValueError, TypeError):
        return {}


def run_env_config(run_dir: str | Path) -> EnvConfig:
    """The dynamics a training run (``policy.zip``, ``curve.csv``, ...) learned on, with the
    current defaults for the rest (sampling and reward play no part in a rollout). A run without
    a ``config.json`` gets the current env."""
    env = _read_env(Path(run_dir) / RUN_CONFIG, DYNAMICS_KEYS)
    return EnvConfig() if env is None else env


def _read_env(path: Path, keys: tuple[str, ...] | None = None) -> EnvConfig | None:
    if not path.exists():
        return None
    try:
        env = json.loads(path.read_text()).get("env", {})
        return EnvConfig.from_dict(env if keys is None else {key: env[key] for key in keys if key in env})
    except json.JSONDecodeError as err:
        raise RunFolderError(f"{path} is not valid JSON ({err}); retrain or delete it") from err
    except (TypeError, ValueError, AttributeError) as err:
        raise RunFolderError(f"{path} cannot be read ({err}); retrain or delete it") from err


# The learner's settings a run keeps from its start: SAC.load restores the saved ones whatever the
# config says, and the demonstrations are shown again from the library the config names, so a
# resume that names others would go on with a mixture while config.json recorded only the new ones.
# (The buffer's size is the checkpoint's too: SB3 rebuilds the buffer it saved.)
TRAINING_KEYS = ("gamma", "learning_rate", "batch_size", "buffer_size", "tau", "net_arch", "demonstrations",
                 "demo_fraction", "demo_viewpoints")
# What a run started from another run's checkpoint (``train_sac(start_from=...)``) may change: the
# rest shapes the networks or the data the checkpoint learned from. A new discount only changes
# what the critics bootstrap towards (they relearn it from the same transitions), unless the
# reward itself discounts (the capped goal term's shaping follows gamma: its buffered rewards
# would belong to another reward). (Measured in session 16: precise gamma-0.95 policies started at
# 0.99 lost their precision within 15K steps, with or without fitting the critics first.)
START_FROM_KEYS = ("learning_rate", "gamma")
# Reward fields a run started from another may change: the progress term's weight and how it
# measures progress, and the bonus for holding the tool tip on the goal.
# The source's buffered rewards were paid by its rule: the new run pays them again under its own
# (``planners.reward_relabel``, which first checks that the source's config reproduces them), and
# replays its demonstrations under it; a source without a buffer is refilled under the new reward.
START_FROM_REWARD_FIELDS = ("reward.legibility_progress_weight", "reward.legibility_progress_rule",
                            "reward.goal_precision_weight",
                            "reward.goal_precision_radius", "reward.goal_precision_rule",
                            "reward.goal_precision_final_steps")
# Sampling fields a run started from another may change: which scenes it draws more often. The
# reward does not depend on them, so the source's buffered transitions are kept as they are.
START_FROM_SAMPLING_FIELDS = ("sampling.focus_fraction", "sampling.focus_goal_x", "sampling.focus_viewpoints")
# A run started from another may show other demonstrations where both show some: they are kept
# apart from the buffered transitions (``planners.sac_demos.DemoMixReplayBuffer``) and replayed
# from the new run's library at its start, so nothing of the source's library goes on.
START_FROM_DEMO_KEY = "demonstrations"
# The env field that follows the learner's gamma (the CLI sets it so); it changes no reward while
# the goal term is uncapped and the progress term's discount uncompensated.
GAMMA_FOLLOWER = "reward.shaping_discount"


def check_run_folder(env: EnvConfig, folder: str | Path, resume: bool, training: dict[str, Any] | None = None) -> None:
    """Raise ``RunFolderError`` before a training on ``env`` resumes or overwrites a run in
    ``folder`` that learned on another env (say, another weight of the same reward term), or,
    given ``training`` (``TRAINING_KEYS`` of the new run's ``SACConfig``), with other learner
    settings or demonstrations (a run recorded before demonstrations existed had none)."""
    differing = run_differences(env, folder, training)
    if differing:
        what = "resuming it would go on" if resume else "starting here would overwrite it"
        raise RunFolderError(f"{folder} holds a run trained on another env or with other settings "
                             f"({', '.join(differing)} differ); {what} "
                             "with a different one. Give the same options as that run, or another --out for this one.")


def run_differences(env: EnvConfig, folder: str | Path, training: dict[str, Any] | None = None) -> list[str]:
    """What differs between the run recorded in ``folder`` and a training on ``env`` with
    ``training``'s settings ([] where the folder records no run)."""
    folder = Path(folder)
    recorded = recorded_env(folder)
    if recorded is None:
        return []
    differing = differing_fields(recorded, env)
    if training:
        settings = recorded_settings(folder)
        for key, wanted in training.items():
            before = settings.get(key, None if key == "demonstrations" else wanted)
            if key == "demonstrations" and before is not None and wanted is not None:
                before, wanted = Path(before), Path(wanted)
            elif isinstance(before, list):
                before = tuples_from_json(before)
            if not _same(before, wanted):
                differing.append(key)
    return differing


def check_start_from(start_from: str | Path, out_dir: Path, resume: bool,
                     config: Any) -> tuple[Path, list[str], str | None]:
    """The run folder a new run starts from, checked before anything is written: it has a
    checkpoint, and was trained on this env with the same demonstrations and the settings that
    shape the networks (all but ``START_FROM_KEYS``: the learning rate and, where the reward does
    not discount, gamma; ``START_FROM_REWARD_FIELDS``; and another library of demonstrations where
    both show some); raises ``RunFolderError`` saying what is wrong. Returns the folder, the
    reward fields that differ (its buffer is then paid again) and the source's demonstration
    library where the new run shows another (None where it shows the same)."""
    source = Path(start_from)
    if resume:
        raise RunFolderError("--start-from begins a new run from another run's checkpoint; --resume continues the "
                         "output folder's own: give one of them")
    if source.resolve() == out_dir.resolve():
        raise RunFolderError(f"--start-from {source} is the output folder itself; use --resume to continue it")
    if not (source / "checkpoint.zip").exists():
        raise RunFolderError(f"no checkpoint to start from at {source / 'checkpoint.zip'}")
    if recorded_env(source) is None:
        raise RunFolderError(f"{source} has no readable {RUN_CONFIG}: which env and settings its checkpoint learned "
                             "with cannot be checked, so a run cannot start from it")
    kept = {key: getattr(config, key) for key in TRAINING_KEYS if key not in START_FROM_KEYS}
    differing = run_differences(config.env, source, kept)
    if not config.env.reward.discounts_with_learner:
        differing = [name for name in differing if name != GAMMA_FOLLOWER]
    elif not _same(float(recorded_settings(source).get("gamma", config.gamma)), float(config.gamma)):
        raise RunFolderError(f"{source}'s rewards were computed with its own gamma (the capped goal term's shaping, "
                             "or the progress term's compensation, discounts): a run started from it cannot change "
                             "gamma")
    source_demos = recorded_settings(source).get(START_FROM_DEMO_KEY)
    demos_changed = START_FROM_DEMO_KEY in differing and bool(source_demos) and bool(config.demonstrations)
    if demos_changed:
        differing.remove(START_FROM_DEMO_KEY)
    reward_changes = [name for name in differing if name in START_FROM_REWARD_FIELDS]
    changeable = (*START_FROM_REWARD_FIELDS, *START_FROM_SAMPLING_FIELDS)
    differing = [name for name in differing if name not in changeable]
    if differing:
        raise RunFolderError(f"{source} was trained on another env or with other settings ({', '.join(differing)} "
                             f"differ); a run started from it keeps all but {', '.join(START_FROM_KEYS)} (and "
                             f"{', '.join(changeable)}): give that run's options")
    return source, reward_changes, source_demos if demos_changed else None


def _same(a: Any, b: Any) -> bool:
    """Equal, with floats as config.json rounds them (older runs wrote pi as 3.14159)."""
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-9)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def differing_fields(recorded: Any, wanted: Any, prefix: str = "") -> list[str]:
    """The fields of two (nested) config dataclasses that differ (``_same``)."""
    out: list[str] = []
    for f in fields(wanted):
        a, b = getattr(recorded, f.name), getattr(wanted, f.name)
        if is_dataclass(a) and is_dataclass(b):
            out += differing_fields(a, b, f"{prefix}{f.name}.")
        elif not _same(a, b):
            out.append(prefix + f.name)
    return out
