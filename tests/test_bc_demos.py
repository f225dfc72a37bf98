"""Demonstration sets beyond side and top (planners.demo_set): which scenes and viewpoints, the
held-out viewpoints kept out, recording at a lower rate, resuming, and the shipped sets."""

import json

import numpy as np
import pytest

from planners.bc import BCConfig, build_dataset, demo_stride
from planners.demo_set import (
    DEFAULT_VIEWS_DEMOS_DIR,
    UNSEEN_VIEWPOINTS,
    DemoSetConfig,
    angle_between_views,
    decimated,
    demo_file_names,
    demo_scenarios,
    generate_demos,
)
from planners.demos import DemoLibrary, scenarios_match
from robot.viewpoint import Viewpoint


def test_the_default_set_is_the_shipped_paper_set():
    """The default recipe names exactly the 60 shipped side/top demonstrations, file by file."""
    library = DemoLibrary.load()
    config = DemoSetConfig()
    scenarios = demo_scenarios(config)
    assert len(scenarios) == len(library) == 60
    for entry, scenario, name in zip(library.entries, scenarios, demo_file_names(scenarios, config), strict=True):
        assert entry["file"] == name
        assert scenarios_match(entry["scenario_obj"], scenario, 1e-12) and entry["scenario"]["seed"] == scenario.seed


def test_drawn_viewpoints_keep_away_from_the_held_out_ones():
    config = DemoSetConfig(viewpoints=(), sampled=300, seed=5, held_out_margin=15.0)
    scenarios = demo_scenarios(config)
    held_out = [Viewpoint.parse(v) for v in UNSEEN_VIEWPOINTS]
    angles = [angle_between_views(s.viewpoint, h) for s in scenarios for h in held_out]
    assert min(angles) >= 15.0
    views = {s.viewpoint for s in scenarios}
    assert len(views) == 300  # each its own viewpoint
    assert any(v.distance is not None for v in views) and any(v.distance is None for v in views)
    assert [s.seed for s in scenarios] == list(range(5, 305))
    assert demo_file_names(scenarios, config)[:2] == ["demo_view_000.npz", "demo_view_001.npz"]


def test_angle_between_views():
    side, top = Viewpoint.preset("side"), Viewpoint.preset("top")
    assert angle_between_views(side, top) == pytest.approx(90.0)
    assert angle_between_views(Viewpoint(-45, 45), Viewpoint(-45, 45, 1.5)) == pytest.approx(0.0, abs=1e-6)


def test_config_says_what_is_wrong():
    with pytest.raises(ValueError, match="empty"):
        DemoSetConfig(viewpoints=(), sampled=0)
    with pytest.raises(ValueError, match="neither a preset"):
        DemoSetConfig(viewpoints=("front",))
    with pytest.raises(ValueError, match="save_rate"):
        DemoSetConfig(save_rate=0)


def test_decimated_demo_keeps_the_motion_and_bc_keeps_the_80_ms_step():
    demo = DemoLibrary.load().get(3)
    low = decimated(demo, 25.0)
    assert low.rate == pytest.approx(25.0) and len(low.times) == 101
    np.testing.assert_array_equal(low.joints, demo.joints[::10])
    config = BCConfig(state_noise=0.0)
    assert demo_stride(demo, config) == 20 and demo_stride(low, config) == 2
    x_full, y_full = build_dataset([demo], config)
    x_low, y_low = build_dataset([low], config)
    np.testing.assert_allclose(x_low, x_full)  # the same training pairs from a tenth of the samples
    np.testing.assert_allclose(y_low, y_full)
    with pytest.raises(ValueError, match="does not divide"):
        decimated(demo, 60.0)
    with pytest.raises(ValueError, match="whole number of samples"):
        demo_stride(decimated(demo, 50.0), BCConfig(downsample=3))


def test_generate_a_sampled_set_and_resume(tmp_path):
    """Two drawn-view demonstrations at 50 Hz with the recipe in the index; a second run with
    resume keeps the files, one without it records them again."""
    config = DemoSetConfig(viewpoints=(), sampled=2, seed=77, save_rate=50.0)
    paths = generate_demos(tmp_path, config, progress=False)
    library = DemoLibrary.load(tmp_path)
    assert [p.name for p in paths] == ["demo_view_000.npz", "demo_view_001.npz"] and len(library) == 2
    demo = library.get(0)
    assert demo.rate == pytest.approx(50.0) and demo.scenario.viewpoint.name == "custom"
    assert np.linalg.norm(np.asarray(demo.info["ik_error"])) < 0.02
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["recipe"]["sampled"] == 2 and index["recipe"]["save_rate"] == 50.0
    stamps = [p.stat().st_mtime_ns for p in paths]
    generate_demos(tmp_path, config, progress=False, resume=True)
    assert [p.stat().st_mtime_ns for p in paths] == stamps
    other = DemoSetConfig(viewpoints=(), sampled=2, seed=78, save_rate=50.0)  # other scenes, same names
    generate_demos(tmp_path, other, progress=False, resume=True)
    assert DemoLibrary.load(tmp_path).get(0).scenario.seed == 78


def test_shipped_views_set_follows_its_recipe_and_holds_out_the_unseen_viewpoints():
    library = DemoLibrary.load(DEFAULT_VIEWS_DEMOS_DIR)
    recipe = json.loads((DEFAULT_VIEWS_DEMOS_DIR / "index.json").read_text())["recipe"]
    config = DemoSetConfig(per_viewpoint=recipe["per_viewpoint"], viewpoints=tuple(recipe["viewpoints"]),
                           seed=recipe["seed"], include_hard_case=recipe["include_hard_case"],
                           sampled=recipe["sampled"], held_out_margin=recipe["held_out_margin"],
                           save_rate=recipe["save_rate"])
    scenarios = demo_scenarios(config)
    assert len(library) == len(scenarios)
    for entry, scenario in zip(library.entries, scenarios, strict=True):
        assert scenarios_match(entry["scenario_obj"], scenario, 1e-9)
    held_out = [Viewpoint.parse(v) for v in UNSEEN_VIEWPOINTS]
    drawn = [e["scenario_obj"].viewpoint for e in library.entries if e["scenario_obj"].viewpoint.name == "custom"]
    assert len(drawn) == recipe["sampled"] >= 100
    assert min(angle_between_views(v, h) for v in drawn for h in held_out) >= recipe["held_out_margin"] >= 10
    seeds = {e["scenario"]["seed"] for e in library.entries} | {e["scenario"]["seed"] for e in DemoLibrary.load().entries}
    assert len(seeds) == len(library) + 60 and max(seeds) < 10_000  # disjoint from each other and the evaluation
    assert sum(p.stat().st_size for p in DEFAULT_VIEWS_DEMOS_DIR.iterdir()) < 5e6
