"""Demonstration sets: which scenes and viewpoints the legible expert demonstrates, and recording
them into a folder of ``planners.demos`` files with its index.

The shipped sets: ``data/demos`` (30 side + 30 top, the paper's set; the expert condition replays
it) and ``data/demos-views`` (beyond the paper: one demonstration from each of many viewpoints
drawn over azimuth and elevation, for behaviour cloning on any viewpoint). The viewpoints the
issue holds out for testing (``UNSEEN_VIEWPOINTS``) are kept out of the drawn ones.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from planners.demos import DEFAULT_DEMOS_DIR, DemoError, Demonstration, file_slug, scenarios_match, write_index
from robot.paths import shipped
from robot.scenario import Scenario, ScenarioSampling, sample_scenario
from robot.viewpoint import Viewpoint, ViewpointRange

DEFAULT_VIEWS_DEMOS_DIR = shipped("data", "demos-views")
# How the shipped data/demos-views was recorded (its index keeps the recipe too).
VIEWS_SET_COMMAND = ("legible demos --out data/demos-views --per-viewpoint 100 --no-hard-case --sampled 400 "
                     "--seed 800 --save-rate 25")


# The viewpoints issue 12 holds out to test generalisation (azimuth, elevation[, distance]):
# sampled demonstration viewpoints keep ``held_out_margin`` degrees away from each of them.
UNSEEN_VIEWPOINTS = ("-90,30", "-45,30", "180,60", "-45,45,1.5")


@dataclass(frozen=True)
class DemoSetConfig:
    """A demonstration set: ``per_viewpoint`` demonstrations from each of ``viewpoints`` (the
    shipped ``data/demos``: 30 side + 30 top, the paper's), plus ``sampled`` demonstrations each
    from its own viewpoint drawn from ``viewpoint_range`` (beyond the paper: the shipped
    ``data/demos-views``), none within ``held_out_margin`` degrees of viewing direction of a
    ``held_out`` viewpoint, so that those stay unseen."""

    per_viewpoint: int = 30
    viewpoints: tuple[str, ...] = ("side", "top")  # presets or "AZ,EL[,DIST]"
    seed: int = 0  # scenario seeds are seed + i; held-out evaluation uses 10_000 and up
    include_hard_case: bool = True  # demos 0 and 1 of each fixed viewpoint: the on-the-way scene and its swap
    sampling: ScenarioSampling = field(default_factory=ScenarioSampling)
    sampled: int = 0
    viewpoint_range: ViewpointRange = field(default_factory=ViewpointRange)
    held_out: tuple[str, ...] = UNSEEN_VIEWPOINTS
    held_out_margin: float = 10.0  # degrees between viewing directions
    # Rate the recordings are saved at (Hz): the expert records at 250 Hz (the paper's rate);
    # a lower rate keeps every n-th sample of it, the same motion in a fifth of the space at 50 Hz.
    save_rate: float = 250.0

    def __post_init__(self) -> None:
        if self.per_viewpoint < 0 or self.sampled < 0:
            raise ValueError("per_viewpoint and sampled must not be negative")
        if not (self.per_viewpoint and self.viewpoints) and not self.sampled:
            raise ValueError("the set is empty: give viewpoints and per_viewpoint >= 1, or sampled >= 1")
        if self.save_rate <= 0:
            raise ValueError(f"save_rate must be positive, got {self.save_rate}")
        if not 0 <= self.held_out_margin < 90:
            raise ValueError(f"held_out_margin must lie in [0, 90) degrees, got {self.held_out_margin}")
        for view in (*self.viewpoints, *self.held_out):
            Viewpoint.parse(view)  # says what is allowed


def angle_between_views(a: Viewpoint, b: Viewpoint) -> float:
    """Degrees between two viewing directions (projection type and distance aside)."""
    cosine = float(np.clip(np.dot(a.forward, b.forward), -1.0, 1.0))
    return float(np.degrees(np.arccos(cosine)))


def sample_demo_viewpoint(rng: np.random.Generator, config: DemoSetConfig) -> Viewpoint:
    """A viewpoint from the range, drawn again while it lies near a held-out one."""
    held_out = [Viewpoint.parse(v) for v in config.held_out]
    for _ in range(1000):
        viewpoint = config.viewpoint_range.sample(rng)
        if all(angle_between_views(viewpoint, h) >= config.held_out_margin for h in held_out):
            return viewpoint
    raise ValueError(f"no viewpoint of {config.viewpoint_range} lies {config.held_out_margin} degrees "
                     f"away from the held-out ones {config.held_out}")


def demo_scenarios(config: DemoSetConfig = DemoSetConfig()) -> list[Scenario]:
    scenarios = []
    for v, name in enumerate(config.viewpoints):
        viewpoint = Viewpoint.parse(name)
        for i in range(config.per_viewpoint):
            seed = config.seed + v * config.per_viewpoint + i
            if config.include_hard_case and i < 2:
                # the paper's on-the-way scene, and the same objects with the roles swapped
                scenario = Scenario.on_the_way(viewpoint)
                scenario = scenario.swapped() if i == 1 else scenario
                scenario = Scenario(scenario.goal, scenario.distraction, viewpoint, seed)
            else:
                scenario = sample_scenario(np.random.default_rng(seed), config.sampling, viewpoint=viewpoint, seed=seed)
            scenarios.append(scenario)
    first = config.seed + len(config.viewpoints) * config.per_viewpoint
    for j in range(config.sampled):
        rng = np.random.default_rng(first + j)
        scenarios.append(sample_scenario(rng, config.sampling, viewpoint=sample_demo_viewpoint(rng, config),
                                         seed=first + j))
    return scenarios


def demo_file_names(scenarios: Sequence[Scenario], config: DemoSetConfig) -> list[str]:
    """demo_<preset>_NN.npz for the fixed viewpoints, demo_view_NNN.npz for the sampled ones."""
    fixed = len(config.viewpoints) * config.per_viewpoint
    names: list[str] = []
    counts: dict[str, int] = {}
    for k, scenario in enumerate(scenarios):
        if k >= fixed:
            names.append(f"demo_view_{k - fixed:03d}.npz")
            continue
        label = file_slug(scenario.viewpoint.label)
        counts[label] = counts.get(label, 0) + 1
        names.append(f"demo_{label}_{counts[label] - 1:02d}.npz")
    return names


def generate_demos(out_dir: str | Path = DEFAULT_DEMOS_DIR, config: DemoSetConfig = DemoSetConfig(),
                   expert=None, progress: bool = True, resume: bool = False) -> list[Path]:
    """Plan and record every demonstration of the set into ``out_dir`` (the index last). With
    ``resume``, a file already there for the same scenario is kept (an interrupted run goes on)."""
    from planners.expert import ExpertConfig, LegibleOptimizer

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    optimizer = LegibleOptimizer(expert or ExpertConfig())
    scenarios = demo_scenarios(config)
    jobs = list(zip(demo_file_names(scenarios, config), scenarios, strict=True))
    written: list[tuple[str, Demonstration]] = []
    iterator: Iterable = jobs
    bar = None
    if progress:
        from robot.progress import track

        bar = track(jobs, "demonstrations", unit="demo")
        iterator = bar
    for file, scenario in iterator:
        demo = _recorded(out_dir / file, scenario, config.save_rate) if resume else None
        if demo is None:
            demo = decimated(optimizer.demonstration(scenario, seed=scenario.seed), config.save_rate)
            demo.save(out_dir / file)
        written.append((file, demo))
        if bar is not None:
            bar.note(f"legibility {demo.info.get('legibility', float('nan')):.2f}")
    write_index(out_dir, written, asdict(config))
    return [out_dir / f for f, _ in written]


def decimated(demo: Demonstration, rate: float) -> Demonstration:
    """Every n-th sample of ``demo`` for ``rate`` Hz; its own rate must be a whole multiple of it."""
    step = demo.rate / rate
    if abs(step - round(step)) > 1e-6 or round(step) < 1:
        raise ValueError(f"save_rate {rate:g} Hz does not divide the recording rate {demo.rate:g} Hz")
    keep = np.arange(0, len(demo.times), int(round(step)))
    return Demonstration(demo.times[keep], demo.joints[keep], demo.scenario, demo.source,
                         {**demo.info, "recorded_rate_hz": demo.rate}, demo.name)


def _recorded(path: Path, scenario: Scenario, rate: float) -> Demonstration | None:
    """The demonstration already at ``path`` if it is the one for ``scenario``, at ``rate`` Hz."""
    try:
        demo = Demonstration.load(path)
    except DemoError:
        return None
    same = (scenarios_match(demo.scenario, scenario, 1e-9) and demo.scenario.seed == scenario.seed
            and abs(demo.rate - rate) < 1e-6 * rate)
    return demo if same else None
