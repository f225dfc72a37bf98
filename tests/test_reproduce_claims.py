"""The paper's claims judged on model participants' scores: paired across participants, counted
as the server counts them, and the verdict follows the data (constructed score tables whose
answer is clear: a 15% lift, an equal pair, a reversed pair, a lift far beyond 15%)."""

import numpy as np
import pytest

from app.reproduce.claims import equivalence_p, participant_cells, study_claims, training_claims, wilcoxon_p
from study.scoring import summarize

VIEWS = ["side", "top"]
PLANNERS = ["expert", "bc", "sac", "rlmix"]


def fake_study(means: dict, n: int = 30, noise: float = 0.02, seed: int = 0, excluded_outlier: bool = True) -> dict:
    """A study's simulation output as ``app.reproduce.study_run`` stores it: per participant one
    trial per condition, score = the condition's mean + a participant effect + noise."""
    rng = np.random.default_rng(seed)
    trials, participants = [], []
    for k in range(n + excluded_outlier):
        pid = f"p{k}"
        outlier = excluded_outlier and k == n
        participants.append({"participant_id": pid, "excluded": outlier,
                             "exclusion": "failed the attention check" if outlier else None, "completed": True})
        effect = rng.normal(0, 0.05)
        for (planner, view), mean in means.items():
            score = 1.0 if outlier else float(np.clip(mean + effect + rng.normal(0, noise), 0, 1))
            trials.append({"participant_id": pid, "role": "main", "planner": planner, "viewpoint": view,
                           "scenario_index": 0, "score": score, "correct": True, "paused": True, "t_pause": 1.0,
                           "excluded_because": None, "answered_at": "2026-01-01T00:00:00+00:00"})
        # A trial the server left out (replayed) never counts.
        trials.append({**trials[-1], "score": 0.0, "excluded_because": "video started more than once"})
    conditions = []
    for planner, view in means:
        scores = [t["score"] for t in trials if (t["planner"], t["viewpoint"]) == (planner, view)
                  and t["excluded_because"] is None and t["participant_id"] != f"p{n}"]
        conditions.append({"planner": planner, "viewpoint": view, **summarize(scores).to_dict(), "accuracy": 1.0})
    return {"timing": "native", "viewpoints": VIEWS, "planners": PLANNERS,
            "simulation": {"results": {"participants": participants, "conditions": conditions}, "trials": trials}}


def verdicts(study: dict) -> dict[str, str]:
    return {c.id: c.verdict for c in study_claims(study)}


def test_the_paper_as_it_reads_holds():
    means = {("expert", "side"): 0.50, ("expert", "top"): 0.50, ("bc", "side"): 0.45, ("bc", "top"): 0.56,
             ("sac", "side"): 0.575, ("sac", "top"): 0.575, ("rlmix", "side"): 0.575, ("rlmix", "top"): 0.281}
    study = fake_study(means)
    assert verdicts(study) == {"bc-equals-expert": "holds", "bc-top": "holds", "sac-above": "holds",
                               "rlmix-top": "holds", "rlmix-side": "holds"}
    claims = {c.id: c for c in study_claims(study)}
    assert "n = 30 participants" in claims["sac-above"].measured  # the excluded participant is not counted
    assert "includes the paper's 0.281" in claims["rlmix-top"].explanation


def test_the_opposite_does_not_hold_and_a_far_bigger_lift_only_partly():
    reversed_means = {("expert", "side"): 0.6, ("expert", "top"): 0.6, ("bc", "side"): 0.3, ("bc", "top"): 0.3,
                      ("sac", "side"): 0.4, ("sac", "top"): 0.4, ("rlmix", "side"): 0.7, ("rlmix", "top"): 0.6}
    assert verdicts(fake_study(reversed_means)) == {"bc-equals-expert": "does not hold", "bc-top": "does not hold",
                                                    "sac-above": "does not hold", "rlmix-top": "does not hold",
                                                    "rlmix-side": "does not hold"}
    bigger = {**reversed_means, ("bc", "side"): 0.6, ("bc", "top"): 0.6, ("sac", "side"): 0.95, ("sac", "top"): 0.95}
    assert verdicts(fake_study(bigger))["sac-above"] == "partly holds"


def test_too_few_participants_support_nothing():
    means = {("expert", "side"): 0.50, ("expert", "top"): 0.50, ("bc", "side"): 0.45, ("bc", "top"): 0.56,
             ("sac", "side"): 0.575, ("sac", "top"): 0.575, ("rlmix", "side"): 0.575, ("rlmix", "top"): 0.281}
    # Three participants and large noise: no test can reach p < 0.05.
    found = verdicts(fake_study(means, n=3, noise=0.3, seed=1))
    assert found["bc-top"] == "not supported" and found["bc-equals-expert"] == "not supported"


def test_a_missing_planner_is_not_measured():
    study = fake_study({("sac", "side"): 0.6, ("sac", "top"): 0.6, ("rlmix", "side"): 0.6, ("rlmix", "top"): 0.3})
    study["planners"] = ["sac", "rlmix"]
    found = verdicts(study)
    assert found["bc-equals-expert"] == found["sac-above"] == "not measured" and found["rlmix-top"] == "holds"


def test_paired_cells_and_tests():
    study = fake_study({("sac", "top"): 0.6, ("rlmix", "top"): 0.3}, n=5)
    cells = participant_cells(study["simulation"])
    assert sorted(cells) == [f"p{k}" for k in range(5)]  # the excluded one left out
    assert all(set(c) == {("sac", "top"), ("rlmix", "top")} for c in cells.values())
    from scipy import stats

    d = np.array([0.3, 0.25, 0.31, 0.2, 0.28, 0.33])
    assert wilcoxon_p(d, "greater") == pytest.approx(stats.wilcoxon(d, alternative="greater").pvalue)
    assert wilcoxon_p(np.zeros(4)) == 1.0
    assert equivalence_p(np.full(8, 0.001) + np.linspace(-0.01, 0.01, 8), 0.1) < 0.05
    assert equivalence_p(d, 0.1) > 0.5


def test_the_training_claims_read_the_curves_and_the_evaluation():
    family = {"paper": True, "label": "sac (LegibleReach-v0, Eq. 1)", "final_steps": 200_000,
              "final_success": 1.0, "final_success_sd": 0.0, "final_return": -18.0, "final_return_sd": 1.0,
              "seeds": [{"steps_to_95": 70_000}, {"steps_to_95": 55_000}, {"steps_to_95": 55_000}]}
    evaluation = {"summary": [{"planner": "sac", "viewpoint": "side", "success_rate": 1.0},
                              {"planner": "sac", "viewpoint": "top", "success_rate": 0.97}]}
    found = {c.id: c for c in training_claims({"families": [family]}, evaluation)}
    assert found["sac-success"].verdict == "holds" and "70K, 55K, 55K" in found["sac-success"].statistics
    assert found["sac-return"].verdict == "does not hold"
    evaluation["summary"][1]["success_rate"] = 0.8
    assert {c.id: c for c in training_claims({"families": [family]}, evaluation)}["sac-success"].verdict == "does not hold"
