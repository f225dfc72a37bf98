"""From planned motion to study clip: the study's timing law on the shipped planners' motions,
within the xArm6's limits, one clip length; colours from the deployment's secret; the study
file's timing fields."""

from dataclasses import replace

import numpy as np
import pytest
from study_helpers import fast_study

from planners.base import make_planner
from robot.limits import motion_peaks
from robot.trajectory import first_arrival
from study.clip_pipeline import ClipCheck, assignment_colors, check_visibility, clip_samples, study_timed
from study.clip_specs import clip_specs
from study.definition import ClipChecks, StudyDefinitionError, load_study, parse_study

PLANNERS = ("expert", "bc", "sac", "rlmix", "straight")


@pytest.fixture(scope="module")
def motions():
    """Each shipped planner's own motion on the default study's first scene, from the top."""
    scenario = load_study().scenarios[0].scenario("top")
    return {name: make_planner(name).plan(scenario) for name in PLANNERS}


def test_native_timing_keeps_each_planners_timing_within_the_arms_limits_and_one_length(motions):
    study = load_study()
    assert study.timing == "native"
    native_arrivals = {}
    for name, motion in motions.items():
        timed = study_timed(motion, study)
        peaks = motion_peaks(timed.times, timed.joints, timed.tip_positions)
        assert peaks.within_limits, f"{name}: {peaks}"
        assert timed.duration == pytest.approx(study.clip_seconds)
        assert timed.metadata["study_timing"] == "native"
        if not motion_peaks(motion.times, motion.joints, motion.tip_positions).within_limits:
            assert timed.metadata["retimed"]["by"] == "toppra"  # SAC's dash is slowed to the arm's limits
        arrival = first_arrival(timed)
        native_arrivals[name] = None if arrival is None else timed.times[arrival]
    # Native timing keeps the planners' own speeds: SAC still arrives long before the expert.
    assert native_arrivals["sac"] < native_arrivals["expert"] - 1.0


def test_equal_timing_gives_every_planner_one_arrival_time_and_one_length(motions):
    study = replace(load_study("study/paper_equal_timing.toml"))
    assert study.slug == "paper-equal-timing" and study.timing == "equal"
    frame = 1 / study.render.fps
    for name, motion in motions.items():
        if first_arrival(motion) is None:
            continue  # a motion that never reaches the goal has no arrival to align (BC, sometimes)
        shown = clip_samples(study_timed(motion, study), study.render.fps)
        assert shown.duration == pytest.approx(study.clip_seconds, abs=frame)
        arrival = shown.times[first_arrival(shown)]
        assert abs(arrival - study.arrival_seconds) <= frame, f"{name} arrives at {arrival:.3f} s"
        peaks = motion_peaks(shown.times, shown.joints, shown.tip_positions)
        assert peaks.within_limits, f"{name}: {peaks}"


def test_colour_assignments_come_from_the_secret_not_the_study_file():
    study = load_study()
    keys = [spec.motion_key for spec in clip_specs(study)]
    first = [assignment_colors(b"secret one", key, 0)["goal"] for key in keys]
    assert first == [assignment_colors(b"secret one", key, 0)["goal"] for key in keys]  # stable per deployment
    # The study's public seed plays no part; another deployment's secret gives other colours.
    reseeded = [spec.motion_key for spec in clip_specs(replace(study, seed=study.seed + 1))]
    assert [assignment_colors(b"secret one", key, 0)["goal"] for key in reseeded] == first
    other = [assignment_colors(b"secret two", key, 0)["goal"] for key in keys]
    assert other != first
    # Over the catalogue both colours are the goal's in assignment 0, and 1 exchanges them.
    assert 0.25 < np.mean([g == "blue" for g in first]) < 0.75
    for key in keys:
        a, b = assignment_colors(b"secret one", key, 0), assignment_colors(b"secret one", key, 1)
        assert a["goal"] == b["distraction"] and a["distraction"] == b["goal"] and a["goal"] != a["distraction"]
    with pytest.raises(ValueError, match="assignment"):
        assignment_colors(b"secret one", keys[0], 2)


def test_visibility_counts_pixels_against_the_first_frame_until_arrival():
    checks = ClipChecks()
    colors = {"goal": "blue", "distraction": "orange"}
    times = np.arange(6) / 5.0
    counts = [{"blue": 40, "orange": 30}, {"blue": 40, "orange": 30}, {"blue": 38, "orange": 12},
              {"blue": 40, "orange": 30}, {"blue": 0, "orange": 30}, {"blue": 0, "orange": 30}]
    check = ClipCheck("clip")
    check_visibility(check, counts, colors, times, window=4, checks=checks)  # arrives at frame 4: covering the goal is arriving
    assert check.hidden_at == pytest.approx(0.4) and check.visible_fraction == {"goal": 0.95, "distraction": 0.4}
    assert not check.passed and "distraction is hidden at 0.40 s" in check.failures[0]
    fine = ClipCheck("clip")
    check_visibility(fine, counts, colors, times, window=2, checks=checks)
    assert fine.passed and fine.checked_until == pytest.approx(0.2)


def test_study_file_timing_fields_and_clip_length_in_the_texts():
    study = load_study()
    assert study.clip_seconds == 4.0 and "(4 seconds each)" in study.consent and "{clip_seconds}" not in study.consent
    data = {"study": {"slug": "s"}, "design": {"scenarios": [{"goal": [0.6, 0, 0.01], "distraction": [0.4, 0, 0.01]}],
                                              "timing": "equal", "clip_seconds": 5, "arrival_seconds": 3.0},
            "text": {"consent": "videos of {clip_seconds} seconds"}, "checks": {"min_legibility_gap": 0.2}}
    parsed = parse_study(data)
    assert (parsed.timing, parsed.clip_seconds, parsed.arrival_seconds) == ("equal", 5.0, 3.0)
    assert parsed.consent == "videos of 5 seconds" and parsed.checks.min_legibility_gap == 0.2
    for change, message in ((("design", "timing", "fast"), "timing"), (("design", "arrival_seconds", 6), "must not exceed"),
                            (("design", "clip_seconds", True), "clip_seconds"), (("checks", "colour", 1), "unknown"),
                            (("design", "planners", ["nobody"]), "choose from")):
        bad = {k: dict(v) for k, v in data.items()}
        section, key, value = change
        bad[section][key] = value
        with pytest.raises(StudyDefinitionError, match=message):
            parse_study(bad)


def test_stored_definitions_read_back_with_their_timing():
    from study.definition import study_from_dict

    study = fast_study()
    back = study_from_dict(study.to_dict())
    assert back == study
    old = study.to_dict()
    for key in ("checks", "timing", "clip_seconds", "arrival_seconds", "planner_options"):  # stored before these existed
        del old[key]
    assert study_from_dict(old) == replace(study, checks=ClipChecks(), timing="native", clip_seconds=4.0)


def test_visibility_ends_where_the_gripper_footprint_reaches_the_object():
    """The check's arrival radius is the gripper's footprint around the tool tip plus the
    object's radius, from the MuJoCo model: closer than that, covering the goal is landing on it."""
    from robot.model import load_model

    model = load_model()
    footprint = max(max(model.geom(name).size[0], model.geom(name).size[1]) + abs(model.geom(name).pos[1])
                    for name in ("gripper_body", "gripper_finger_left", "gripper_finger_right"))
    radius = model.geom("goal_object").size[0]
    assert ClipChecks().arrival_radius == pytest.approx(footprint + radius, abs=1e-9)
