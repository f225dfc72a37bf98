"""Helpers for tests and benchmarks: a small, fast version of the shipped study that every
machine can build (every planner name is played by the straight-line planner, clips are tiny
and short), so nothing depends on trained artefacts."""

from __future__ import annotations

from dataclasses import replace

from study.definition import RenderSpec, StudyDefinition, load_study

FAST_RENDER = RenderSpec(width=160, height=128, fps=5, format="mp4")


def fast_study(slug: str = "paper", duration: float = 1.0, fmt: str = "mp4", **changes) -> StudyDefinition:
    return replace(load_study(), slug=slug, render=replace(FAST_RENDER, format=fmt), **changes)


def straight_planners(duration: float = 1.0) -> dict:
    """Every planner name mapped to one straight-line planner of ``duration`` seconds."""
    from planners.straight import StraightPlanner

    planner = StraightPlanner(duration=duration)
    return {name: planner for name in ("expert", "bc", "sac", "rlmix", "straight")}
