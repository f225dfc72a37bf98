"""The paper's claims, each beside what this run measured, with a verdict in words.

The human-study claims (Sec. IV-B, Fig. 7) are tested on the model participants of each study
(native and equal timing): every model participant sees every condition, so each comparison is
*paired across participants* (a participant's score in one condition minus its score in the
other; where a condition is pooled over the views, the participant's mean over them). The test
is the Wilcoxon signed-rank test (``scipy.stats.wilcoxon``, zero differences dropped), one-sided
where the paper claims a direction. "About the same" is tested for equivalence with two
one-sided Wilcoxon signed-rank tests (TOST) within +-``EQUIVALENCE_MARGIN`` of the reference's
mean score, and the mean difference must lie within that margin too (the Wilcoxon tests locate
the pseudo-median, the figure shows means); "roughly 15 % above" holds when the lift is significant and lies between half and
twice the paper's. Every test is at alpha = 0.05, not corrected for the number of tests. The
training claims (Fig. 5) are read from the SAC runs' learning curves and the held-out
evaluation.

Verdicts: *holds*, *partly holds* (the direction, not the size), *does not hold* (the opposite
is significant, or the number is outside the stated range), *not supported* (no significant
difference either way; more participants might tell), *not measured* (a planner is missing).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

ALPHA = 0.05
EQUIVALENCE_MARGIN = 0.10  # "about the same": within 10% of the reference's mean score
PAPER_LIFT = 0.15  # "roughly 15% higher"
LIFT_RANGE = (PAPER_LIFT / 2, PAPER_LIFT * 2)  # "roughly": between half and twice
PAPER_RLMIX_TOP = 0.281
PAPER_FINAL_SUCCESS = 0.95  # "reached almost 100%": at least 95% at the end of the runs
PAPER_STEPS = 190_000  # "after about 200K steps": the seeds' common curve reaches (nearly) that far
PAPER_FINAL_RETURN = -50.0  # "converged ... to around -50"
RETURN_RANGE = (-75.0, -25.0)  # "around -50": within +-50%
SUCCESS_CLAIM = "SAC's success rate reaches almost 100% after about 200K steps (3 seeds)"
RETURN_CLAIM = f"SAC's episode return converges to about {PAPER_FINAL_RETURN:g}"
TEST_NAME = ("Wilcoxon signed-rank test (scipy.stats.wilcoxon), paired across model participants; "
             f"equivalence: two one-sided Wilcoxon tests (TOST) within ±{EQUIVALENCE_MARGIN:.0%} of the reference's "
             f"mean, and the mean difference within that margin; alpha = {ALPHA}, no correction for multiple tests")

Cells = dict[str, dict[tuple[str, str], float]]  # participant -> (planner, viewpoint) -> score


@dataclass
class Claim:
    id: str
    claim: str  # the paper's claim, in our words
    source: str  # where the paper says it
    timing: str  # native, equal, or "-" (not a study claim)
    measured: str  # what this run measured
    statistics: str  # the test and its result
    verdict: str
    explanation: str

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------- paired data
def participant_cells(simulation: dict) -> Cells:
    """Each counted model participant's mean score per condition (its counted study trials)."""
    counted = {p["participant_id"] for p in simulation["results"]["participants"] if not p["excluded"]}
    scores: dict[str, dict[tuple[str, str], list[float]]] = {}
    for t in simulation["trials"]:
        if (t["role"] == "main" and t["answered_at"] and t["excluded_because"] is None and t["score"] is not None
                and t["participant_id"] in counted):
            scores.setdefault(t["participant_id"], {}).setdefault((t["planner"], t["viewpoint"]), []).append(t["score"])
    return {pid: {cell: float(np.mean(values)) for cell, values in cells.items()} for pid, cells in scores.items()}


Measure = Callable[[dict[tuple[str, str], float]], float | None]


def condition(planner: str, viewpoint: str) -> Measure:
    return lambda cells: cells.get((planner, viewpoint))


def pooled(planner: str, viewpoints: list[str]) -> Measure:
    """A participant's mean over the views (None unless it has every view)."""
    def measure(cells: dict[tuple[str, str], float]) -> float | None:
        values = [cells.get((planner, v)) for v in viewpoints]
        present = [v for v in values if v is not None]
        return None if len(present) < len(values) else float(np.mean(present))

    return measure


def paired(cells: Cells, a: Measure, b: Measure) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) per participant who has both."""
    pairs = [(a(c), b(c)) for c in cells.values()]
    pairs = [(x, y) for x, y in pairs if x is not None and y is not None]
    return np.array([x for x, _ in pairs], float), np.array([y for _, y in pairs], float)


def wilcoxon_p(differences: np.ndarray, alternative: str = "two-sided") -> float:
    """p of the Wilcoxon signed-rank test (1.0 when every difference is zero)."""
    from scipy import stats

    d = np.asarray(differences, float)
    if len(d) == 0 or not np.any(d != 0):
        return 1.0
    return float(stats.wilcoxon(d, alternative=alternative, zero_method="wilcox").pvalue)


def equivalence_p(differences: np.ndarray, margin: float) -> float:
    """TOST: p that the median difference lies within +-margin (the larger one-sided p)."""
    d = np.asarray(differences, float)
    if len(d) == 0:
        return 1.0
    return max(wilcoxon_p(d + margin, "greater"), wilcoxon_p(d - margin, "less"))


def directional(p_claimed: float, p_two_sided: float, opposite: bool, says: tuple[str, str, str]) -> tuple[str, str]:
    """The verdict on a claimed direction: *holds* when it is significant (one-sided), *does not
    hold* when the opposite one is (two-sided, ``opposite``: the mean lies the other way), else
    *not supported*; ``says`` is the explanation for each, in that order."""
    if p_claimed < ALPHA:
        return "holds", says[0]
    if p_two_sided < ALPHA and opposite:
        return "does not hold", says[1]
    return "not supported", says[2]


def equivalent(p_equivalence: float, p_two_sided: float, mean_difference: float, margin: float,
               says: tuple[str, str, str]) -> tuple[str, str]:
    """The verdict on "about the same": *holds* when the TOST is significant and the mean
    difference lies within the margin, *does not hold* when a difference is significant, else
    *not supported*."""
    if p_equivalence < ALPHA and abs(mean_difference) < margin:
        return "holds", says[0]
    if p_two_sided < ALPHA:
        return "does not hold", says[1]
    return "not supported", says[2]


def _fmt_p(p: float) -> str:
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def _pair_text(a: np.ndarray, b: np.ndarray, names: tuple[str, str]) -> str:
    d = a - b
    return (f"{names[0]} {a.mean():.3f}, {names[1]} {b.mean():.3f}; mean difference {d.mean():+.3f} "
            f"(median {np.median(d):+.3f}), n = {len(d)} participants")


# ---------------------------------------------------------------------- the study claims
def study_claims(study: dict) -> list[Claim]:
    """The Fig. 7 claims on one study's model participants."""
    timing, views = study["timing"], study["viewpoints"]
    cells = participant_cells(study["simulation"])
    have = set(study["planners"]) & {c["planner"] for c in study["simulation"]["results"]["conditions"] if c["n"]}
    out = []

    def missing(claim_id: str, claim: str, source: str, needed: set[str]) -> bool:
        absent = sorted(needed - have)
        if absent:
            out.append(Claim(claim_id, claim, source, timing, "-", "-", "not measured",
                             f"no scored trials of {', '.join(absent)} in this study"))
        return bool(absent)

    claim = "BC (imitation learning) scores about the same as the expert (both views)"
    if not missing("bc-equals-expert", claim, "Sec. IV-B, Fig. 7", {"bc", "expert"}):
        bc, expert = paired(cells, pooled("bc", views), pooled("expert", views))
        margin = EQUIVALENCE_MARGIN * expert.mean()
        p_eq, p_diff = equivalence_p(bc - expert, margin), wilcoxon_p(bc - expert)
        lift = bc.mean() / expert.mean() - 1 if expert.mean() else math.nan
        verdict, why = equivalent(p_eq, p_diff, bc.mean() - expert.mean(), margin, (
            f"BC's mean is within ±{EQUIVALENCE_MARGIN:.0%} of the expert's ({lift:+.0%})",
            f"BC scores {'below' if lift < 0 else 'above'} the expert ({lift:+.0%})",
            f"neither a difference nor equivalence within ±{margin:.3f} is shown ({lift:+.0%})"))
        out.append(Claim("bc-equals-expert", claim, "Sec. IV-B, Fig. 7", timing,
                         _pair_text(bc, expert, ("BC", "expert")),
                         f"equivalence within ±{margin:.3f}: {_fmt_p(p_eq)}; difference (two-sided): {_fmt_p(p_diff)}",
                         verdict, why))

    claim = "BC scores better than the expert in the top view"
    if "top" in views and not missing("bc-top", claim, "Sec. IV-B", {"bc", "expert"}):
        bc, expert = paired(cells, condition("bc", "top"), condition("expert", "top"))
        p_up, p_diff = wilcoxon_p(bc - expert, "greater"), wilcoxon_p(bc - expert)
        d = float((bc - expert).mean())
        verdict, why = directional(p_up, p_diff, d < 0, (f"BC is {d:.3f} above the expert from the top",
                                                         f"BC is {abs(d):.3f} below the expert from the top",
                                                         f"no significant difference from the top ({d:+.3f})"))
        out.append(Claim("bc-top", claim, "Sec. IV-B", timing, _pair_text(bc, expert, ("BC top", "expert top")),
                         f"BC > expert (one-sided): {_fmt_p(p_up)}; two-sided: {_fmt_p(p_diff)}", verdict, why))

    claim = f"SAC (reinforcement learning) scores roughly {PAPER_LIFT:.0%} above BC and the expert"
    if not missing("sac-above", claim, "Abstract, Sec. IV-B, Fig. 7", {"sac", "bc", "expert"}):
        tests, lifts, texts = [], [], []
        for other in ("expert", "bc"):
            sac, base = paired(cells, pooled("sac", views), pooled(other, views))
            lift = sac.mean() / base.mean() - 1 if base.mean() else math.nan
            tests.append((wilcoxon_p(sac - base, "greater"), wilcoxon_p(sac - base), lift))
            lifts.append(lift)
            texts.append(f"vs {other}: {_pair_text(sac, base, ('SAC', other))}, lift {lift:+.0%}")
        above = all(p < ALPHA for p, _, _ in tests)
        below = any(p2 < ALPHA and lift < 0 for _, p2, lift in tests)
        in_range = all(LIFT_RANGE[0] <= lift <= LIFT_RANGE[1] for lift in lifts)
        lift_words = " and ".join(f"{lift:+.0%}" for lift in lifts)
        if above and in_range:
            verdict, why = "holds", f"SAC is above both by {lift_words} (paper: about +15%)"
        elif above:
            verdict, why = "partly holds", (f"SAC is above both, but by {lift_words}, outside 'roughly 15%' "
                                            f"({LIFT_RANGE[0]:.1%}-{LIFT_RANGE[1]:.0%})")
        elif below:
            verdict, why = "does not hold", f"SAC scores below at least one of them ({lift_words})"
        else:
            verdict, why = "not supported", f"SAC is not significantly above both ({lift_words})"
        out.append(Claim("sac-above", claim, "Abstract, Sec. IV-B, Fig. 7", timing, "; ".join(texts),
                         "; ".join(f"SAC > {o} (one-sided): {_fmt_p(p)}" for o, (p, _, _) in zip(("expert", "BC"), tests,
                                                                                               strict=True)),
                         verdict, why))

    claim = (f"RL-Mix (SAC told the wrong view) scores poorly in the top view ({PAPER_RLMIX_TOP}): "
             "viewpoint conditioning is essential")
    if "top" in views and not missing("rlmix-top", claim, "Sec. IV-B, Fig. 7, Sec. V", {"sac", "rlmix"}):
        sac, mix = paired(cells, condition("sac", "top"), condition("rlmix", "top"))
        p_down, p_diff = wilcoxon_p(sac - mix, "greater"), wilcoxon_p(sac - mix)
        cell = next(c for c in study["simulation"]["results"]["conditions"]
                    if c["planner"] == "rlmix" and c["viewpoint"] == "top")
        inside = cell["ci_low"] is not None and cell["ci_low"] <= PAPER_RLMIX_TOP <= cell["ci_high"]
        absolute = (f"RL-Mix top {cell['mean']:.3f} [{cell['ci_low']:.3f}, {cell['ci_high']:.3f}] "
                    f"({'includes' if inside else 'excludes'} the paper's {PAPER_RLMIX_TOP})"
                    if cell["ci_low"] is not None else f"RL-Mix top {cell['mean']}")
        d = float((sac - mix).mean())
        verdict, why = directional(p_down, p_diff, d < 0, (
            f"told the wrong view, SAC loses {d:.3f} from the top; {absolute}",
            f"RL-Mix scores above SAC from the top ({-d:+.3f}); {absolute}",
            f"no significant loss from the top ({-d:+.3f}); {absolute}"))
        out.append(Claim("rlmix-top", claim, "Sec. IV-B, Fig. 7, Sec. V", timing,
                         _pair_text(sac, mix, ("SAC top", "RL-Mix top")),
                         f"SAC > RL-Mix from the top (one-sided): {_fmt_p(p_down)}", verdict, why))

    claim = "RL-Mix in the side view still scores about as well as SAC"
    if "side" in views and not missing("rlmix-side", claim, "Sec. IV-B", {"sac", "rlmix"}):
        sac, mix = paired(cells, condition("sac", "side"), condition("rlmix", "side"))
        margin = EQUIVALENCE_MARGIN * sac.mean()
        p_eq, p_diff = equivalence_p(mix - sac, margin), wilcoxon_p(mix - sac)
        d = float((mix - sac).mean())
        verdict, why = equivalent(p_eq, p_diff, d, margin, (
            f"within ±{EQUIVALENCE_MARGIN:.0%} of SAC from the side ({d:+.3f})",
            f"RL-Mix differs from SAC from the side ({d:+.3f})",
            f"neither a difference nor equivalence within ±{margin:.3f} is shown (mean difference {d:+.3f})"))
        out.append(Claim("rlmix-side", claim, "Sec. IV-B", timing, _pair_text(mix, sac, ("RL-Mix side", "SAC side")),
                         f"equivalence within ±{margin:.3f}: {_fmt_p(p_eq)}; difference: {_fmt_p(p_diff)}", verdict, why))
    return out


# ---------------------------------------------------------------------- the training claims
def training_claims(curves: dict, evaluation: dict) -> list[Claim]:
    """Fig. 5: SAC's success reaches almost 100% and its return about -50 over ~200K steps, 3 seeds."""
    family = next((f for f in curves["families"] if f["paper"]), None)
    out = []
    if family is None:
        for claim_id, claim in (("sac-success", SUCCESS_CLAIM), ("sac-return", RETURN_CLAIM)):
            out.append(Claim(claim_id, claim, "Sec. IV-A, Fig. 5", "-", "-", "-", "not measured",
                             "no learning curve of the sac planner's runs has an evaluation yet"))
        return out
    seeds = len(family["seeds"])
    held_out = [s for s in evaluation["summary"] if s["planner"] == "sac"]
    held_text = ", ".join(f"{s['viewpoint']} {s['success_rate']:.0%}" for s in held_out)
    measured = (f"{family['label']}: {seeds} seed(s), {family['final_steps']:,} steps; last evaluation "
                f"success {family['final_success']:.0%} ± {family['final_success_sd']:.0%} (SD over seeds); "
                f"held-out success (2 cm) {held_text or '-'}")
    ok = family["final_success"] >= PAPER_FINAL_SUCCESS and all(s["success_rate"] >= PAPER_FINAL_SUCCESS for s in held_out)
    steps_to_95 = [s["steps_to_95"] for s in family["seeds"]]
    reached = ", ".join("never" if s is None else f"{s // 1000}K" for s in steps_to_95)
    complete = seeds >= 3 and family["final_steps"] >= PAPER_STEPS
    shortfall = "".join([
        "" if seeds >= 3 else f"; only {seeds} seed(s), not 3",
        "" if family["final_steps"] >= PAPER_STEPS else
        f"; the seeds' common curve reaches only {family['final_steps'] // 1000}K of the paper's 200K steps"])
    out.append(Claim("sac-success", SUCCESS_CLAIM, "Sec. IV-A, Fig. 5", "-", measured,
                     f"success stays ≥ 95% from: {reached} steps (per seed)",
                     "holds" if ok and complete else "partly holds" if ok else "does not hold",
                     ("every seed ends at or above 95%, and so does the held-out evaluation" if ok else
                      "the success rate ends below 95%") + shortfall))
    ret, sd = family["final_return"], family["final_return_sd"]
    inside = RETURN_RANGE[0] <= ret <= RETURN_RANGE[1]
    out.append(Claim("sac-return", RETURN_CLAIM, "Fig. 5",
                     "-", f"last evaluation return {ret:.1f} ± {sd:.1f} (SD over seeds)",
                     f"'about -50' read as {RETURN_RANGE[0]:g} to {RETURN_RANGE[1]:g}",
                     "holds" if inside else "does not hold",
                     "within the range" if inside else
                     "the return's scale depends on the episode's set-up (tool tip, motor model, sampler), which is not "
                     "the paper's exactly; the curve's shape (a quick rise, then flat) is in Fig. 5"))
    return out
