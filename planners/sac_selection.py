"""A SAC run's training-time evaluation, and the policies kept by it (model selection).

Every ``eval_every`` steps the run plays its deterministic policy on fixed scenes drawn as
training draws them (seeds from ``EVAL_SEED_BASE``; ``legible evaluate``'s held-out scenes start
at 10,000 and never meet them) and records, per evaluation: return, success within 2 cm and
10 cm, median final distance, success per viewpoint, and the legibility to goal under equal
timing (``planners.evaluate.equal_timing_legibility``: the figure the issue's targets are stated
in), overall and per viewpoint.

Two selections keep a policy each (``SELECTIONS``): ``best_policy.zip`` ranks by success, then
return; ``best_legible_policy.zip`` ranks the evaluations that reach ``LEGIBLE_MIN_SUCCESS`` by
their legibility to goal. The legibility of a run's policy moves by up to about 0.01 between
evaluations 5K steps apart (`sac-arc-w300-demos` seed 1 at 195K and 200K on 100 held-out scenes per view:
0.695 and 0.687 from the side), as much as the gap to the expert it is measured against, while
its return, which the first selection ranks second, mixes legibility with Eq. 1's time pressure.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planners.sac_runs import RunFolderError
from robot.env import LegibleReachEnv
from robot.rollout import rollout

EVAL_SEED_BASE = 1_000_000  # evaluation scenarios never coincide with training resets
LEGIBLE_MIN_SUCCESS = 0.95  # the success target: a less precise policy is not ranked by legibility
VIEWS = ("side", "top")  # the presets reported on their own; drawn viewpoints count in the overall figures


def evaluate_policy_success(model, env: LegibleReachEnv, episodes: int, seed_base: int = EVAL_SEED_BASE) -> dict[str, float]:
    """Deterministic rollouts of ``model`` (anything with SB3's ``predict``) on the scenes
    ``env.reset(seed=seed_base + i)`` draws: return, success at 2 cm and 10 cm (ever reached
    during the episode), median final distance, success per viewpoint, and the legibility to goal
    under equal timing overall and per viewpoint (the mean over the episodes that arrive and can
    be retimed; NaN where none does)."""
    from planners.evaluate import EvaluationConfig, equal_timing_legibility, nanmean

    timing = EvaluationConfig()

    def policy(obs: np.ndarray, _step: int) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    episodes_by_view: dict[str, list[tuple[bool, float]]] = {view: [] for view in VIEWS}
    returns, success, success10, final, legibility = [], [], [], [], []
    for i in range(episodes):
        env.reset(seed=seed_base + i)  # draws the scene as a training reset does
        assert env.scenario is not None  # set by reset()
        trajectory = rollout(env, policy, env.scenario, "sac")
        distance = np.linalg.norm(trajectory.tip_positions[1:] - np.asarray(trajectory.scenario.goal), axis=1)
        to_goal = equal_timing_legibility(trajectory, trajectory.scenario.viewpoint, timing)["legibility_to_goal_equal"]
        returns.append(trajectory.metadata["return"])
        success.append(trajectory.success)
        success10.append(bool(distance.min() <= env.config.paper_success_tolerance))
        final.append(trajectory.metadata["final_distance"])
        legibility.append(to_goal)
        episodes_by_view.setdefault(trajectory.scenario.viewpoint.name, []).append((trajectory.success, to_goal))
    stats = {
        "mean_return": float(np.mean(returns)),
        "success_rate": float(np.mean(success)),
        "success_rate_10cm": float(np.mean(success10)),
        "median_final_distance": float(np.median(final)),
        "legibility_to_goal_equal": nanmean(legibility),
    }
    for view in VIEWS:
        rows = episodes_by_view[view]
        stats[f"success_rate_{view}"] = float(np.mean([ok for ok, _ in rows])) if rows else math.nan
        stats[f"legibility_to_goal_equal_{view}"] = nanmean([value for _, value in rows])
    return stats


def _number(row: dict[str, Any], key: str) -> float:
    """A curve figure, NaN where an older run's row has none ('' in its curve.csv)."""
    value = row.get(key, math.nan)
    return math.nan if value in ("", None) else float(value)


def selection_key(stats: dict[str, Any]) -> tuple[float, float]:
    """How training-time evaluations rank for ``best_policy.zip``: success within 2 cm first (the
    figure the runs fall short on when a seed oscillates late), then the return (Eq. 1 plus the
    run's own terms, so a legibility reward ranks legibility among policies that reach)."""
    return (_number(stats, "success_rate"), _number(stats, "mean_return"))


def legible_selection_key(stats: dict[str, Any]) -> tuple[float, float] | None:
    """How they rank for ``best_legible_policy.zip``: among evaluations with success within 2 cm
    of at least ``LEGIBLE_MIN_SUCCESS``, by legibility to goal under equal timing (then success);
    None (not ranked) below that success or without a legibility figure."""
    legibility, rate = _number(stats, "legibility_to_goal_equal"), _number(stats, "success_rate")
    if math.isnan(legibility) or not rate >= LEGIBLE_MIN_SUCCESS:
        return None
    return (legibility, rate)


@dataclass(frozen=True)
class Selection:
    """One policy a run keeps: the file, the record of the evaluation it came from, the ranking."""

    policy: str
    record: str
    key: Callable[[dict[str, Any]], tuple[float, float] | None]


BEST = Selection("best_policy.zip", "best.json", selection_key)
BEST_LEGIBLE = Selection("best_legible_policy.zip", "best_legible.json", legible_selection_key)
SELECTIONS = (BEST, BEST_LEGIBLE)


def read_best(out_dir: Path, selection: Selection = BEST) -> dict | None:
    """The run's kept evaluation for ``selection`` (its record), or None when it has none."""
    path = out_dir / selection.record
    if not path.exists() or not (out_dir / selection.policy).exists():
        return None
    try:
        record = dict(json.loads(path.read_text()))
    except ValueError as err:
        raise RunFolderError(f"{path} is not valid JSON ({err}); delete it and {selection.policy} to start the "
                             "selection afresh") from err
    return {key: math.nan if value is None else value for key, value in record.items()}  # null: no figure


def keep_if_best(model, out_dir: Path, row: dict, best: dict | None, selection: Selection = BEST) -> dict | None:
    """Save ``model`` as the run's ``selection`` policy when evaluation ``row`` outranks ``best``
    (an equal rank keeps the earlier one; an unranked row never replaces it); returns the kept
    row after it."""
    rank = selection.key(row)
    if rank is None:
        return best
    if best is not None:
        kept = selection.key(best)
        if kept is not None and rank <= kept:
            return best
    tmp = out_dir / selection.policy.replace(".zip", ".tmp.zip")
    model.save(tmp)
    tmp.replace(out_dir / selection.policy)
    # NaN (no legibility figure: no episode arrived) as null, so that the record is strict JSON.
    plain = {key: None if isinstance(value, float) and math.isnan(value) else value for key, value in row.items()}
    (out_dir / selection.record).write_text(json.dumps(plain, indent=2, allow_nan=False))
    return row


def selection_files() -> tuple[str, ...]:
    """Every file the selections write into a run folder."""
    return tuple(name for selection in SELECTIONS for name in (selection.policy, selection.record))
