"""ScenarioSampling's focus (session 22): a share of the scenes seen from the named viewpoints
draw their goal's x again from a range, for a fine-tune on the scenes a policy is weakest on;
off, every seed gives the scene it gave before."""

import numpy as np
import pytest

from robot.scenario import ScenarioSampling, sample_scenario
from robot.viewpoint import Viewpoint

NEAR = (0.25, 0.40)


def scenes(sampling, count=300, viewpoint=None):
    return [sample_scenario(np.random.default_rng(seed), sampling, viewpoint=viewpoint, seed=seed)
            for seed in range(count)]


def test_off_it_spends_no_draw_every_seed_gives_its_scene():
    default = scenes(ScenarioSampling())
    assert scenes(ScenarioSampling(focus_fraction=0.0, focus_goal_x=(0.3, 0.31))) == default


def test_every_focused_view_scene_has_its_goal_in_the_range_and_the_other_views_are_untouched():
    focused = scenes(ScenarioSampling(focus_fraction=1.0, focus_goal_x=NEAR))
    default = scenes(ScenarioSampling())
    top = [s for s in focused if s.viewpoint.name == "top"]
    assert len(top) > 100 and all(NEAR[0] <= s.goal[0] <= NEAR[1] for s in top)
    # the side scenes spend no draw on the focus: the same scene for the same seed
    for ours, theirs in zip(focused, default, strict=True):
        if theirs.viewpoint.name == "side" and ours.viewpoint.name == "side":
            assert ours == theirs
    for s in focused:  # the checks still hold on what is returned
        assert np.linalg.norm(np.subtract(s.goal, s.distraction)[:2]) >= 0.06
        assert s.viewpoint.projected_distance(s.goal, s.distraction) >= 0.1


def test_a_share_of_the_focused_view_s_scenes_is_focused():
    top = Viewpoint.preset("top")
    def near(sampling):
        return np.mean([NEAR[0] <= s.goal[0] <= NEAR[1] for s in scenes(sampling, 600, viewpoint=top)])
    before, half = near(ScenarioSampling()), near(ScenarioSampling(focus_fraction=0.5, focus_goal_x=NEAR))
    assert 0.2 < before < 0.4  # goal x is uniform over 0.25-0.75 m
    assert half == pytest.approx(0.5 + 0.5 * before, abs=0.06)


@pytest.mark.parametrize("options, message", [
    ({"focus_fraction": 1.5}, "share of the scenes"),
    ({"focus_goal_x": (0.4, 0.3)}, "low < high"),
    ({"focus_goal_x": (0.4,)}, "low < high"),
])
def test_a_bad_focus_is_refused_saying_why(options, message):
    with pytest.raises(ValueError, match=message):
        ScenarioSampling(**options)
