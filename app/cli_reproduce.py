"""``legible reproduce``: regenerate the paper's evidence in one command (``app.reproduce``)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from planners.registry import PLANNER_NAMES

console = Console()


def reproduce_command(
    out: Path = typer.Option(None, "--out", "-o", help="report folder (default reports/<today>); a rerun into the "
                                                       "same folder skips the stages it already finished"),
    episodes: int = typer.Option(None, min=1, help="held-out evaluation episodes per planner and view "
                                                   "(default EvaluationConfig's: 20)"),
    participants: int = typer.Option(100, min=1, max=10_000, help="model participants per study"),
    seed: int = typer.Option(0, help="model participant k draws from numpy.random.default_rng((seed, k))"),
    study: list[Path] = typer.Option(None, "--study", help="study files (repeat; default: the paper's study under "
                                                           "native timing, then paper_equal_timing.toml)"),
    planner: list[str] = typer.Option(None, "--planner", "-p", help=f"planners to evaluate (repeat; default all: "
                                                                     f"{', '.join(PLANNER_NAMES)})"),
    workers: int = typer.Option(None, min=1, help="clip render processes (default: one per core)"),
    retrain: bool = typer.Option(False, help="train BC and SAC afresh into the report folder first (hours at the "
                                             "paper's settings: Table I, 200K steps x 3 seeds)"),
    retrain_steps: int = typer.Option(200_000, min=1, help="with --retrain: SAC steps per seed (below 200,000 the "
                                                            "report says REDUCED SETTINGS)"),
    retrain_seeds: int = typer.Option(3, min=1, max=10, help="with --retrain: SAC seeds"),
    bc_epochs: int = typer.Option(None, min=1, help="with --retrain: BC epochs (default BCConfig's, Table II)"),
    machine_note: str = typer.Option("", help="a note on the machine's load for the report (e.g. 'two SAC "
                                              "trainings running')"),
) -> None:
    """Evaluate every planner, build the study's clips under native and equal timing, serve each study on a free
    local port, run model participants through it, and write reports/<date>/report.html and report.md with the
    figures (Fig. 5, Fig. 7 predicted), the evaluation and speed tables and the paper's claims beside what this
    run measured (paired Wilcoxon signed-rank tests across model participants, a verdict per claim and timing)."""
    from app.reproduce.config import DEFAULT_EPISODES, ReproduceConfig, RetrainConfig, default_out_dir
    from app.reproduce.pipeline import reproduce
    from study.definition import StudyDefinitionError, load_study

    unknown = [p for p in planner or [] if p not in PLANNER_NAMES]
    if unknown:
        raise typer.BadParameter(f"unknown planner(s) {', '.join(unknown)}; choose from {', '.join(PLANNER_NAMES)}",
                                 param_hint="--planner")
    studies = tuple(study) if study else ReproduceConfig.studies
    slugs = []
    for path in studies:
        try:
            slugs.append(load_study(path).slug)
        except StudyDefinitionError as err:
            raise typer.BadParameter(str(err), param_hint="--study") from None
    if len(set(slugs)) != len(slugs):
        raise typer.BadParameter(f"the study files must have different slugs, got {slugs}", param_hint="--study")
    config = ReproduceConfig(out_dir=out or default_out_dir(), episodes=episodes or DEFAULT_EPISODES,
                             planners=tuple(planner) if planner else ReproduceConfig.planners,
                             participants=participants, seed=seed, studies=studies, workers=workers,
                             retrain=RetrainConfig(retrain_steps, retrain_seeds, bc_epochs) if retrain else None)
    result = reproduce(config, console, machine_note)
    table = Table(title="The paper's claims (see the report for the measurements and statistics)")
    for column in ("claim", "timing", "verdict"):
        table.add_column(column)
    for claim in result.claims:
        table.add_row(claim["claim"], claim["timing"], claim["verdict"])
    console.print(table)
    console.print(f"[green]wrote[/] {result.html}, {result.markdown} and {result.summary} "
                  f"in {result.seconds / 60:.1f} min", soft_wrap=True)


def register(app: typer.Typer) -> None:
    app.command("reproduce")(reproduce_command)
