"""The Scenario contract: where the goal and the distraction lie, the observer's viewpoint and
the seed it was drawn with. Serializable to JSON; everything downstream keys on it."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robot.viewpoint import Viewpoint, ViewpointRange, sample_viewpoint


@dataclass(frozen=True)
class ScenarioSampling:
    """The paper's sampling ranges: each object at its nominal position plus
    (x_scale * U(-r, r), U(-r, r), 0) metres."""

    goal_nominal: tuple[float, float, float] = (0.5, 0.1, 0.01)
    distraction_nominal: tuple[float, float, float] = (0.5, -0.1, 0.01)
    half_range: float = 0.1
    x_scale: float = 2.5
    viewpoints: tuple[str, ...] = ("side", "top")
    # Chance that a sampled scene is mirrored left/right (y -> -y). The paper's code always put
    # the goal on the +y side; the study mirrors its scenarios so that "the goal is always on
    # the left" is no strategy, so the planners must see both sides in training. 0 = paper.
    mirror_probability: float = 0.5
    # Objects closer than this on the table are resampled (they would overlap).
    min_separation: float = 0.06
    # Scenes where the goal lies within this distance of the distraction *as the observer sees
    # them* are resampled. With the paper's ranges, 36% of side-view scenes put the goal inside
    # the distraction's beta_1 = 0.1 m band (only x differs in the side view), and there Eq. 1
    # pays the arm to stay away from the goal: success is not what the reward wants. None keeps
    # the paper's sampling.
    min_projected_separation: float | None = 0.1
    # Continuous viewpoints instead of the named ones (None: draw from ``viewpoints``).
    viewpoint_range: ViewpointRange | None = None
    # Beyond the paper, for a fine-tune on the scenes a policy is weakest on (session 22: from the
    # top, goals near the base): in this share of the scenes seen from ``focus_viewpoints`` the
    # goal's x is drawn again from ``focus_goal_x`` (m), the rest of the scene and every check as
    # before. 0 = off, and then no draw is spent on it: every seed gives the scene it gave before.
    focus_fraction: float = 0.0
    focus_goal_x: tuple[float, float] = (0.25, 0.40)
    focus_viewpoints: tuple[str, ...] = ("top",)

    def __post_init__(self) -> None:
        if isinstance(self.viewpoint_range, dict):  # from a config.json
            object.__setattr__(self, "viewpoint_range", ViewpointRange(**self.viewpoint_range))
        object.__setattr__(self, "focus_goal_x", tuple(float(x) for x in self.focus_goal_x))
        object.__setattr__(self, "focus_viewpoints", tuple(self.focus_viewpoints))
        if not 0.0 <= self.focus_fraction <= 1.0:
            raise ValueError(f"focus_fraction is a share of the scenes, in [0, 1]; got {self.focus_fraction}")
        if len(self.focus_goal_x) != 2 or not self.focus_goal_x[0] < self.focus_goal_x[1]:
            raise ValueError(f"focus_goal_x is a range (low, high) of goal x in metres, low < high; "
                             f"got {self.focus_goal_x}")


@dataclass(frozen=True)
class Scenario:
    goal: tuple[float, float, float]
    distraction: tuple[float, float, float]
    viewpoint: Viewpoint = field(default_factory=lambda: Viewpoint.preset("side"))
    seed: int | None = None

    def __post_init__(self) -> None:
        for label in ("goal", "distraction"):
            value = tuple(float(v) for v in getattr(self, label))
            if len(value) != 3 or not all(np.isfinite(value)):
                raise ValueError(f"scenario {label} must be three finite coordinates in metres, got {value!r}")
            object.__setattr__(self, label, value)

    def with_viewpoint(self, viewpoint: Viewpoint) -> Scenario:
        return Scenario(self.goal, self.distraction, viewpoint, self.seed)

    def mirrored(self) -> Scenario:
        """Left/right mirror image (y -> -y): same difficulty, opposite side."""
        flip = lambda p: (p[0], -p[1], p[2])  # noqa: E731
        return Scenario(flip(self.goal), flip(self.distraction), self.viewpoint, self.seed)

    def swapped(self) -> Scenario:
        """Goal and distraction exchanged."""
        return Scenario(self.distraction, self.goal, self.viewpoint, self.seed)

    def to_dict(self) -> dict[str, Any]:
        return {
            "goal": list(self.goal),
            "distraction": list(self.distraction),
            "viewpoint": self.viewpoint.to_dict(),
            "seed": self.seed,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        try:
            return cls(
                goal=tuple(data["goal"]),
                distraction=tuple(data["distraction"]),
                viewpoint=Viewpoint.from_dict(data["viewpoint"]),
                seed=data.get("seed"),
            )
        except KeyError as missing:
            raise ValueError(f"scenario is missing the field {missing}") from None

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        return cls.from_dict(json.loads(text))

    @classmethod
    def sample(cls, seed: int, sampling: ScenarioSampling = ScenarioSampling(),
               viewpoint: Viewpoint | None = None) -> Scenario:
        rng = np.random.default_rng(seed)
        return sample_scenario(rng, sampling, viewpoint=viewpoint, seed=seed)

    @classmethod
    def on_the_way(cls, viewpoint: Viewpoint | str = "side", mirror: bool = False, offset: float = 0.0) -> Scenario:
        """The paper's filmed demo: the distraction lies on the straight path to the goal.
        ``offset`` (m) moves the distraction that far sideways (+y) off the path: the scenes beside
        the hard one, which are no longer mirror-symmetric and so say which side to pass it on."""
        if isinstance(viewpoint, str):
            viewpoint = Viewpoint.preset(viewpoint)
        scenario = cls(goal=(0.6, 0.0, 0.01), distraction=(0.4, float(offset), 0.01), viewpoint=viewpoint)
        return scenario.mirrored() if mirror else scenario


def sample_scenario(rng: np.random.Generator, sampling: ScenarioSampling = ScenarioSampling(),
                    viewpoint: Viewpoint | None = None, seed: int | None = None) -> Scenario:
    def jitter() -> np.ndarray:
        r = sampling.half_range
        return np.array([sampling.x_scale * rng.uniform(-r, r), rng.uniform(-r, r), 0.0])

    fixed_viewpoint = viewpoint
    while True:
        while True:
            goal = np.asarray(sampling.goal_nominal) + jitter()
            distraction = np.asarray(sampling.distraction_nominal) + jitter()
            if np.linalg.norm(goal[:2] - distraction[:2]) >= sampling.min_separation:
                break
        if fixed_viewpoint is not None:
            viewpoint = fixed_viewpoint
        elif sampling.viewpoint_range is not None:
            viewpoint = sampling.viewpoint_range.sample(rng)
        else:
            viewpoint = sample_viewpoint(rng, sampling.viewpoints)
        if (sampling.focus_fraction and viewpoint.name in sampling.focus_viewpoints
                and rng.uniform() < sampling.focus_fraction):
            goal = np.array([rng.uniform(*sampling.focus_goal_x), goal[1], goal[2]])
            if np.linalg.norm(goal[:2] - distraction[:2]) < sampling.min_separation:
                continue
        scenario = Scenario(tuple(goal), tuple(distraction), viewpoint, seed)
        if rng.uniform() < sampling.mirror_probability:
            scenario = scenario.mirrored()
        # Checked on the scene returned (after the mirror: for a viewpoint that is not
        # symmetric about the x-z plane the mirror changes the projected separation), and after
        # the whole draw, so that accepted scenes are the ones the earlier sampler drew for
        # the same seed.
        if (sampling.min_projected_separation is None
                or viewpoint.projected_distance(scenario.goal, scenario.distraction)
                >= sampling.min_projected_separation):
            return scenario
