"""``legible reproduce``'s stages in order, with progress: (retraining,) evaluation, learning
curves, each study (clips, then model participants through the served study), then the claims,
the figures and the report. Each stage's output is cached in the report folder
(``app.reproduce.cache``); a rerun skips what is finished and recomputes the rest."""

from __future__ import annotations

import datetime
import json
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from rich.console import Console

from app.reproduce import claims as claim_rules
from app.reproduce import stages
from app.reproduce.cache import StageCache
from app.reproduce.config import DEFAULT_EPISODES, ReproduceConfig
from app.reproduce.content import compose
from app.reproduce.figures import predicted_fig7
from app.reproduce.report import write
from app.reproduce.study_run import run_study


@dataclass
class ReproduceResult:
    html: Path
    markdown: Path
    summary: Path
    seconds: float
    claims: list[dict]


def _commit() -> str:
    """The checkout's commit (and whether it has uncommitted changes), where there is one."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return "not a git checkout"
    if head.returncode != 0:
        return "not a git checkout"
    return head.stdout.strip() + (" with uncommitted changes" if dirty.stdout.strip() else "")


def reproduce(config: ReproduceConfig, console: Console | None = None, machine_note: str = "") -> ReproduceResult:
    console = console or Console()
    started = time.monotonic()
    out = Path(config.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cache = StageCache(out)
    loads = [os.getloadavg()[0]]
    names = (["retraining BC and SAC"] if config.retrain else []) + ["evaluation", "learning curves"] + [
        f"study {Path(f).name}: clips, then model participants" for f in config.studies] + ["claims and report"]
    step = iter(range(1, len(names) + 1))

    def stage(text: str) -> None:
        loads.append(os.getloadavg()[0])
        console.rule(f"[bold]stage {next(step)}/{len(names)}: {text}[/]  ({time.monotonic() - started:.0f} s so far)")

    if config.retrain:
        stage(names[0])
        artefacts = stages.retrain(cache, config)
    else:
        artefacts = stages.shipped_artefacts(config)
    stage("evaluation")
    evaluation = stages.evaluation(cache, config, artefacts)
    stage("learning curves")
    curves = stages.curves(cache, config, artefacts)
    studies = []
    for study_file in config.studies:
        stage(f"study {Path(study_file).name}: clips, then model participants")
        studies.append(run_study(cache, config, Path(study_file), artefacts))
    stage("claims and report")
    found = claim_rules.training_claims(curves, evaluation)
    for study in studies:
        found += claim_rules.study_claims(study)
        figure = out / f"fig7_predicted_{study['timing']}_{study['slug']}.png"
        predicted_fig7(study, figure, {("rlmix", "top"): claim_rules.PAPER_RLMIX_TOP})
        study["figure"] = figure.name
    loads.append(os.getloadavg()[0])
    seconds = time.monotonic() - started
    claims = [c.to_dict() for c in found]
    run = {
        "date": datetime.date.today().isoformat(), "seconds": seconds, "commit": _commit(),
        "command": " ".join(["legible", *sys.argv[1:]]) if sys.argv[1:2] == ["reproduce"] else "legible reproduce",
        "machine": {"cpus": os.cpu_count(), "load_start": loads[0], "load_end": loads[-1], "load_max": max(loads),
                    "note": machine_note},
        "config": {"episodes": config.episodes, "episodes_reduced": config.episodes < DEFAULT_EPISODES,
                   "episodes_default": DEFAULT_EPISODES,
                   "participants": config.participants, "seed": config.seed, "observer": asdict(config.observer)},
        "artefacts": {"retrained": artefacts.retrained, "reduced": list(artefacts.reduced)},
        "stages": [{"name": r.name, "seconds": r.seconds, "cached": r.cached} for r in cache.runs],
        "evaluation": evaluation, "curves": curves, "studies": studies,
        "claims": claims,
    }
    html, markdown = write(compose(run), out)
    summary = out / "summary.json"
    summary.write_text(json.dumps({k: v for k, v in run.items() if k != "studies"}
                                  | {"studies": [{k: v for k, v in s.items() if k != "simulation"}
                                                 | {"results": s["simulation"]["results"]["conditions"]}
                                                 for s in studies]}, indent=1, default=str))
    return ReproduceResult(html, markdown, summary, seconds, claims)
