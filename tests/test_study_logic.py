"""Study logic without a server: the study file, orders, scores, statistics, CSV safety."""

import math
from dataclasses import replace

import numpy as np
import pytest

from study import scoring
from study.definition import StudyDefinitionError, load_study, parse_study, study_from_dict
from study.design import insert_attention, study_order, williams_rows
from study.export import safe_cell


def test_default_study_is_the_papers_eight_clip_study():
    study = load_study()
    assert study.conditions == [(p, v) for p in ("expert", "bc", "sac", "rlmix") for v in ("side", "top")]
    assert len(study.main_clips()) == 8
    assert study.practice is not None and study.attention is not None
    assert {q.id for q in study.questionnaire} == {"age_band", "robot_familiarity"}
    assert study_from_dict(study.to_dict()) == study


def test_default_scenarios_never_give_the_answer_away():
    study = load_study()
    scenes = [study.scenarios[i].scenario(v) for _, v, _, i in study.main_clips()]
    # The goal is the far object in some clips and the near one in others, left in some, right in others.
    far = [s.goal[0] > s.distraction[0] for s in scenes]
    left = [s.goal[1] > 0 for s in scenes]
    assert 0 < sum(far) < len(scenes) and 0 < sum(left) < len(scenes)
    # Per viewpoint, every variant appears once.
    for view in study.viewpoints:
        assert sorted(i for _, v, _, i in study.main_clips() if v == view) == [0, 1, 2, 3]
    # The base case is the hard one: the distraction lies on the straight path to the goal.
    start = np.array([0.3, 0.0])
    goal, distraction = np.array(study.scenarios[0].goal[:2]), np.array(study.scenarios[0].distraction[:2])
    direction = (goal - start) / np.linalg.norm(goal - start)
    offset = distraction - start
    assert abs(offset[0] * direction[1] - offset[1] * direction[0]) < 0.005


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8])
def test_williams_square_is_balanced(n):
    rows = williams_rows(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for position in range(n):  # every item at every position equally often
        counts = np.bincount([row[position] for row in rows], minlength=n)
        assert len(set(counts)) == 1
    if n > 1:  # every ordered pair of neighbours equally often
        pairs = {}
        for row in rows:
            for a, b in zip(row, row[1:]):
                pairs[(a, b)] = pairs.get((a, b), 0) + 1
        assert len(pairs) == n * (n - 1) and len(set(pairs.values())) == 1


def test_orders_are_reproducible_and_stored_by_sequence():
    assert study_order(8, 3, "latin_square", 0) == williams_rows(8)[3]
    assert study_order(8, 11, "latin_square", 0) == williams_rows(8)[3]
    assert study_order(8, 5, "shuffle", 7) == study_order(8, 5, "shuffle", 7)
    assert study_order(8, 5, "shuffle", 7) != study_order(8, 6, "shuffle", 7)
    assert study_order(4, 9, "fixed", 0) == [0, 1, 2, 3]
    assert insert_attention([1, 2, 3, 4], "A", None) == [1, 2, "A", 3, 4]
    assert insert_attention([1, 2], "A", 9) == [1, 2, "A"]
    with pytest.raises(ValueError, match="ordering"):
        study_order(3, 0, "random", 0)


def test_score_is_eq_3_4():
    assert scoring.score(1.0, 4.0, True) == pytest.approx(0.75)
    assert scoring.score(1.0, 4.0, False) == 0.0
    assert scoring.score(4.0, 4.0, True) == 0.0
    assert scoring.validate_pause(None, False, 4.0) == 4.0  # not pausing: t_pause = t_video
    assert scoring.validate_pause(4.03, True, 4.0) == 4.0  # decoder rounding at the very end
    for bad, message in [(-0.1, "negative"), (math.nan, "finite"), (math.inf, "finite"), (4.5, "beyond"),
                         (None, "required")]:
        with pytest.raises(scoring.PauseTimeError, match=message):
            scoring.validate_pause(bad, True, 4.0)


def test_summary_statistics():
    s = scoring.summarize([0.2, 0.4, 0.6, 0.8])
    assert s.n == 4 and s.mean == pytest.approx(0.5)
    assert s.sd == pytest.approx(np.std([0.2, 0.4, 0.6, 0.8], ddof=1))
    half = 3.182446305284263 * s.sd / 2  # t(0.975, 3)
    assert (s.ci_low, s.ci_high) == pytest.approx((0.5 - half, 0.5 + half))
    assert scoring.summarize([]).n == 0 and scoring.summarize([]).mean is None
    one = scoring.summarize([0.3])
    assert one.mean == 0.3 and one.sd is None and one.ci_low is None


@pytest.mark.parametrize("value, expected", [
    ("=HYPERLINK(\"x\")", "'=HYPERLINK(\"x\")"), ("+1+1", "'+1+1"), ("-cmd", "'-cmd"), ("@SUM(A1)", "'@SUM(A1)"),
    ("\tx", "'\tx"), ("\rx", "'\rx"), ("plain", "plain"), (-0.5, -0.5), (3, 3), ("-0.5", "-0.5"), (None, ""),
    (True, 1),
])
def test_csv_cells_are_spreadsheet_safe(value, expected):
    assert safe_cell(value) == expected


def _minimal(**design):
    return {"study": {"slug": "s1"}, "design": {"scenarios": [{"goal": [0.6, 0, 0.01], "distraction": [0.4, 0, 0.01]}],
                                                **design}}


@pytest.mark.parametrize("change, message", [
    ({"planners": ["teleport"]}, "unknown planner 'teleport'"),
    ({"viewpoints": ["underneath"]}, "neither a preset"),
    ({"ordering": "random"}, "ordering 'random'"),
    ({"repetitions": 0}, "repetitions"),
    ({"scenarios": [{"goal": [0.6, 0], "distraction": [0.4, 0, 0.01]}]}, "three coordinates"),
    ({"scenarios": []}, "at least one"),
])
def test_bad_study_files_say_what_is_wrong(change, message):
    with pytest.raises(StudyDefinitionError, match=message):
        parse_study(_minimal(**change))


def test_study_file_round_trip(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('[study]\nslug = "mine"\n[design]\nplanners = ["straight"]\nviewpoints = ["top", "30,45"]\n'
                    'repetitions = 2\nordering = "shuffle"\n[[design.scenarios]]\ngoal = [0.6, 0, 0.01]\n'
                    'distraction = [0.4, 0, 0.01]\n')
    study = load_study(path)
    assert study.conditions == [("straight", "top"), ("straight", "30,45")] and len(study.main_clips()) == 4
    assert study.practice is None and study.questionnaire == ()
    (tmp_path / "broken.toml").write_text("[study\n")
    with pytest.raises(StudyDefinitionError, match="not valid TOML"):
        load_study(tmp_path / "broken.toml")
    with pytest.raises(StudyDefinitionError, match="does not exist"):
        load_study(tmp_path / "absent.toml")
    assert replace(study, repetitions=1).main_clips()[0][:2] == ("straight", "top")


def test_opaque_ids_never_spell_a_condition():
    from study.models import REVEALING_WORDS, opaque_id

    for _ in range(3000):
        value = opaque_id()
        assert value[0].isalnum()
        assert not any(word in value.lower() for word in REVEALING_WORDS)
