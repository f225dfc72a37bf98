"""`legible reproduce` end to end on a tiny configuration: one evaluation episode, two 2-clip
studies (native and equal timing; the equal one fails a clip check on purpose, so the
allow-weak path is reported), four model participants through the real server (`legible serve`
in a child process), the shipped learning curves. The report's files exist and hold the claims
table and the figures; a rerun into the same folder takes every stage from the cache."""

import json
import os
import subprocess
import sys

import pytest

from planners.sac import DATA, DEFAULT_POLICY

TINY_STUDY = """
[study]
slug = "{slug}"
[design]
planners = ["sac", "rlmix"]
viewpoints = ["top"]
timing = "{timing}"
clip_seconds = 2.0
arrival_seconds = {arrival}
[[design.scenarios]]
name = "near-and-far"
goal = [0.62, 0.06, 0.01]
distraction = [0.44, -0.08, 0.01]
[render]
width = 160
height = 128
fps = 10
"""
VERDICTS = ("holds", "partly holds", "does not hold", "not supported", "not measured")
PNG = b"\x89PNG\r\n\x1a\n"


def _curve_files() -> dict[str, bytes]:
    return {str(p): p.read_bytes() for p in sorted(DATA.glob("sac*/seed*/curve.csv"))}


def _reproduce(tmp_path, out):
    command = [sys.executable, "-m", "app.cli", "reproduce", "--out", str(out), "--episodes", "1",
               "--planner", "straight", "--planner", "sac", "--participants", "4", "--workers", "1",
               "--study", str(tmp_path / "native.toml"), "--study", str(tmp_path / "equal.toml"),
               "--machine-note", "test run"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=900,
                          env={**os.environ, "COLUMNS": "200", "MUJOCO_GL": "egl"})
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    return done.stdout


@pytest.mark.slow
def test_reproduce_writes_the_report_and_resumes(tmp_path):
    (tmp_path / "native.toml").write_text(TINY_STUDY.format(slug="tiny-native", timing="native", arrival=1.5))
    # Arriving in 1 s is faster than the expert's path allows: the scene's legibility gap cannot
    # be computed, every clip of this study fails that check and is kept through allow-weak.
    (tmp_path / "equal.toml").write_text(TINY_STUDY.format(slug="tiny-equal", timing="equal", arrival=1.0))
    out = tmp_path / "report"
    curves_before = _curve_files()  # (see the rerun below)
    printed = _reproduce(tmp_path, out)
    assert "wrote" in printed and "report.html" in printed

    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    # The claims table, each claim with a verdict in words, the study claims under both timings.
    assert "| claim | paper | timing | this run measured | statistics | verdict | in words |" in md
    claims = summary["claims"]
    assert {c["id"] for c in claims} >= {"sac-success", "sac-return", "rlmix-top"}
    assert {c["timing"] for c in claims if c["id"] == "rlmix-top"} == {"native", "equal"}
    assert all(c["verdict"] in VERDICTS for c in claims)
    rlmix = next(c for c in claims if c["id"] == "rlmix-top" and c["timing"] == "native")
    assert "n = 4 participants" in rlmix["measured"] and "Wilcoxon" in md and "p " in rlmix["statistics"]
    assert "Under native timing" in md and "Under equal timing" in md
    # The figures: PNG files, referenced by both pages.
    figures = ["fig5_learning_curves.png", "fig7_predicted_native_tiny-native.png", "fig7_predicted_equal_tiny-equal.png"]
    for name in figures:
        assert (out / name).read_bytes()[:8] == PNG and (out / name).stat().st_size > 5000
        assert f'<img src="{name}"' in page and f"]({name})" in md
    # The evaluation and speed tables, the reduced episode count said in words.
    assert "| planner | view | n | success 2 cm |" in md and "| planner | view | time to goal (s) |" in md
    assert "1 held-out episodes per planner and view" in md and "fewer than EvaluationConfig's default" in md
    # Both studies were served and taken by the model participants; the weak clips are reported.
    assert [s["slug"] for s in summary["studies"]] == ["tiny-native", "tiny-equal"]
    for slug in ("tiny-native", "tiny-equal"):
        simulation = json.loads((out / "stages" / f"simulation-{slug}.json").read_text())["value"]
        assert simulation["completed"] == 4 and simulation["failed_count"] == 0
        assert {(c["planner"], c["viewpoint"]) for c in simulation["results"]["conditions"]} == {
            ("sac", "top"), ("rlmix", "top")}
    assert "FAIL a clip check and were kept through the build's allow-weak path" in md
    assert "cannot compute the scene's legibility gap" in md
    # Fig. 5 from the shipped runs' curves.
    curves = json.loads((out / "stages" / "curves.json").read_text())["value"]
    # The paper's family is the runs behind the shipped `sac` planner (v1), not the v0 runs.
    paper = [f for f in curves["families"] if f["paper"]]
    assert [f["root"] for f in paper] == [str(DEFAULT_POLICY.parent.parent)] and len(paper[0]["seeds"]) >= 2
    assert "test run" in md  # the machine note

    # A rerun resumes: every stage from the cache, the same claims. A SAC training running on this
    # machine appends to the shipped curves meanwhile; then the curves stage, and it alone, is redone.
    _reproduce(tmp_path, out)
    again = json.loads((out / "summary.json").read_text())
    trained_meanwhile = {"curves"} if _curve_files() != curves_before else set()
    assert again["stages"] and {s["name"] for s in again["stages"] if not s["cached"]} <= trained_meanwhile
    assert [c["verdict"] for c in again["claims"]] == [c["verdict"] for c in claims]
    assert "(cached from an earlier run)" in (out / "report.md").read_text()


def test_the_run_stamps_what_each_shipped_planner_loads():
    """The evaluation's and the clips' cache stamp covers the files every planner class names, so a
    retrained `sac` (LegibleReach-v1), BC or expert recording is never served from an old cache."""
    from app.reproduce.stages import shipped_artefacts_of
    from planners.bc import DEFAULT_BC_DIR
    from planners.demos import DEFAULT_DEMOS_DIR
    from planners.registry import PLANNER_NAMES, artefacts

    paths = shipped_artefacts_of(PLANNER_NAMES)
    assert DEFAULT_POLICY in paths and DEFAULT_POLICY.parent / "config.json" in paths
    assert DEFAULT_BC_DIR in paths and DEFAULT_DEMOS_DIR in paths
    assert set(paths) == {path for name in PLANNER_NAMES for path in artefacts(name)}


def test_a_run_family_is_labelled_by_its_reward_and_an_unreadable_config_does_not_stop_the_label(tmp_path):
    """Fig. 5's families in `legible reproduce` are named by env and reward (the progress term
    with its rule); a config.json that cannot be read is said, not raised."""
    import json
    from dataclasses import asdict

    from app.reproduce.stages import run_label
    from robot.env import EnvConfig
    from robot.files import jsonable
    from robot.reward import RewardConfig

    run = tmp_path / "family" / "seed0"
    run.mkdir(parents=True)
    env = EnvConfig(reward=RewardConfig(legibility_progress_weight=150.0))
    (run / "config.json").write_text(json.dumps({"seed": 0, "env": jsonable(asdict(env))}))
    assert run_label(run.parent) == "family (LegibleReach-v1, Eq. 1 + progress legibility term 150 (score rule))"
    (run / "config.json").write_text(json.dumps({"seed": 0, "env": {"version": "v1", "no_such_field": 1}}))
    assert run_label(run.parent).startswith("family (config.json unreadable:")
