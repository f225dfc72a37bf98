"""The one interface every planner implements: ``plan(scenario) -> Trajectory``."""

from __future__ import annotations

from typing import Callable, Protocol, runtime_checkable

from robot.scenario import Scenario
from robot.trajectory import Trajectory

PLANNER_NAMES = ("expert", "bc", "sac", "rlmix")


@runtime_checkable
class Planner(Protocol):
    name: str

    def plan(self, scenario: Scenario) -> Trajectory:
        """A motion for ``scenario``, planned for the observer at ``scenario.viewpoint``.

        Closed-loop planners (expert replay, BC, SAC, RL-Mix) also accept ``on_step``, called
        with each simulated state as it happens (the viewer streams them)."""


_FACTORIES: dict[str, Callable[..., Planner]] = {}


def register_planner(name: str, factory: Callable[..., Planner]) -> None:
    _FACTORIES[name] = factory


def make_planner(name: str, **kwargs) -> Planner:
    """Build a planner by name (expert, bc, sac, rlmix, straight)."""
    import planners.registry  # noqa: F401  (registers the shipped planners)

    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; choose from {sorted(_FACTORIES)}") from None
    return factory(**kwargs)
