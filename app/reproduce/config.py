"""What one ``legible reproduce`` run does: one configuration object, the full run by default."""

from __future__ import annotations

import datetime
from dataclasses import dataclass, field
from pathlib import Path

from planners.evaluate import EvaluationConfig
from planners.registry import PLANNER_NAMES
from planners.sac import DATA, DEFAULT_POLICY, RUN_FOLDERS
from study.definition import DEFAULT_STUDY_PATH, STUDY_FILES_DIR
from study.model_observer import ObserverConfig

NATIVE_STUDY = DEFAULT_STUDY_PATH  # the paper's study: each planner's own timing
EQUAL_TIMING_STUDY = STUDY_FILES_DIR / "paper_equal_timing.toml"  # the same, every path on one time law
# The learning curves Fig. 5 is drawn from: every shipped SAC run with seed*/curve.csv.
CURVE_ROOTS = tuple(DATA / name for name in dict.fromkeys(RUN_FOLDERS.values()))
# The runs behind the shipped `sac` planner (its policy is seed 0's): the paper's Fig. 5 is three
# such seeds at Table I's settings for 200K steps (the claim says how far the shipped runs are).
PAPER_CURVES = DEFAULT_POLICY.parent.parent
# Held-out episodes per planner and view. EvaluationConfig's default (20, as in the README's
# table); the 100-episode evaluation of the README's SAC figures would not fit the 30-minute
# budget on 2 loaded cores beside the clip rendering.
DEFAULT_EPISODES = EvaluationConfig.episodes


def default_out_dir(root: Path = Path("reports")) -> Path:
    return root / datetime.date.today().isoformat()


@dataclass(frozen=True)
class RetrainConfig:
    """``--retrain``: BC and SAC trained afresh into the report folder. The defaults are the
    paper's (Table I: 200K steps, 3 seeds; Table II: BC's epochs); anything less is reported as
    *reduced settings* on every page of the report."""

    sac_steps: int = 200_000
    sac_seeds: int = 3
    bc_epochs: int | None = None  # None: BCConfig's (Table II)

    @property
    def reduced(self) -> list[str]:
        from planners.bc import BCConfig

        out = []
        if self.sac_steps < 200_000:
            out.append(f"SAC {self.sac_steps:,} steps per seed (Table I: 200,000)")
        if self.sac_seeds < 3:
            out.append(f"SAC {self.sac_seeds} seed(s) (paper: 3)")
        if self.bc_epochs is not None and self.bc_epochs < BCConfig.epochs:
            out.append(f"BC {self.bc_epochs} epochs (Table II: {BCConfig.epochs})")
        return out


@dataclass(frozen=True)
class ReproduceConfig:
    out_dir: Path = field(default_factory=default_out_dir)
    episodes: int = DEFAULT_EPISODES
    planners: tuple[str, ...] = PLANNER_NAMES  # evaluated (the studies' planners come from their files)
    participants: int = 100
    seed: int = 0  # model participant k of a study draws from default_rng((seed, k))
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    studies: tuple[Path, ...] = (NATIVE_STUDY, EQUAL_TIMING_STUDY)
    curve_roots: tuple[Path, ...] = CURVE_ROOTS
    paper_curves: Path = PAPER_CURVES
    workers: int | None = None  # render processes (None: one per core)
    retrain: RetrainConfig | None = None

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.participants < 1:
            raise ValueError("episodes and participants must be at least 1")
        if not self.studies:
            raise ValueError("at least one study file is needed")
