"""``legible study simulate``: pilot a running study with model participants (``app.simulate``)."""

from __future__ import annotations

import asyncio
import logging
import os
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table

from robot.paths import runtime_dir

console = Console()
log = logging.getLogger("legible.simulate")


def _token(token: str | None, data_dir: Path) -> str:
    """The researcher token: given, from LEGIBLE_STUDY_TOKEN, or the server's data_dir/token (never generated here)."""
    token = token or os.environ.get("LEGIBLE_STUDY_TOKEN")
    if token:
        return token
    path = Path(data_dir) / "token"
    if path.is_file() and path.read_text().strip():
        return path.read_text().strip()
    raise typer.BadParameter(f"no researcher token: pass --token, set LEGIBLE_STUDY_TOKEN, or point --data-dir at the "
                             f"server's data directory (no {path})", param_hint="--token")


def _fetch_results(url: str, token: str, slug: str) -> dict:
    import httpx

    response = httpx.get(f"{url.rstrip('/')}/api/researcher/studies/{slug}/results", params={"participants": "simulated"},
                         headers={"Authorization": f"Bearer {token}"}, timeout=120)
    response.raise_for_status()
    return response.json()


def simulate_with_progress(url: str, token: str, definition, participants: int, seed: int = 0, config=None):
    """``app.simulate.simulate`` with a progress bar per stage (motions, trials), logged to the
    ``legible.simulate`` logger every 5%; raises SimulationError or OSError."""
    from app.simulate import simulate
    from study.model_observer import ObserverConfig

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console) as progress:
        tasks: dict[str, TaskID] = {}
        last_logged: dict[str, int] = {}

        def on_progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = progress.add_task("fetching the clips' motions" if stage == "motions"
                                                 else f"{participants} model participants: trials", total=total)
            progress.update(tasks[stage], completed=done, total=total)
            step = max(1, total // 20)
            if done == total or done - last_logged.get(stage, -step) >= step:
                last_logged[stage] = done
                log.info("%s %d/%d", stage, done, total)

        return asyncio.run(simulate(url, token, definition, participants, seed, config or ObserverConfig(),
                                    on_progress=on_progress))


def register(app: typer.Typer) -> None:
    study_app = typer.Typer(help="Pilot a study with model participants.", no_args_is_help=True)
    app.add_typer(study_app, name="study")

    @study_app.command("simulate")
    def simulate_command(
        participants: int = typer.Option(10, "--participants", "-n", min=1, max=10_000, help="model participants"),
        url: str = typer.Option("http://127.0.0.1:8000", help="the running study service (legible serve)"),
        token: str = typer.Option(None, help="researcher token (default: LEGIBLE_STUDY_TOKEN or DATA_DIR/token)"),
        study: Path = typer.Option(None, "--study", help="the study file the server serves (default: the paper's)"),
        data_dir: Path = typer.Option(runtime_dir(), "--data-dir", help="the server's data directory (for its token)"),
        seed: int = typer.Option(0, help="participant k draws from numpy.random.default_rng((seed, k))"),
        lapse_rate: float = typer.Option(None, min=0.0, max=1.0, help="override the model's lapse rate"),
        threshold: float = typer.Option(None, min=0.51, max=0.99, help="override the mean confidence threshold"),
        log_file: Path = typer.Option(None, help="progress log (default: DATA_DIR/simulate.log)"),
    ) -> None:
        """Run N model participants concurrently through the study's HTTP API (consent, play, a real-time wait,
        pause, answer, questionnaire, completion). They are stored as simulated: scored and counterbalanced like
        people, left out of the human aggregates, marked in the CSV and on the dashboard."""
        from dataclasses import replace

        from app.cli_study import _definition
        from app.simulate import SimulationError
        from study.model_observer import ObserverConfig

        definition = _definition(study)
        config = ObserverConfig()
        if lapse_rate is not None:
            config = replace(config, lapse_rate=lapse_rate)
        if threshold is not None:
            config = replace(config, threshold_mean=threshold, threshold_min=min(config.threshold_min, threshold),
                             threshold_max=max(config.threshold_max, threshold))
        secret = _token(token, data_dir)
        log_path = log_file or Path(data_dir) / "simulate.log"
        log_path.parent.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(log_path)
        handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.info("simulating %d participants against %s, study %s, seed %d", participants, url, definition.slug, seed)
        try:
            report = simulate_with_progress(url, secret, definition, participants, seed, config)
        except (SimulationError, OSError) as err:
            console.print(f"[red]simulation failed:[/] {err}")
            log.info("failed: %s", err)
            raise typer.Exit(1) from None
        for warning in report.warnings:
            console.print(f"[yellow]warning:[/] {warning}")
            log.info("warning: %s", warning)
        console.print(f"{report.completed} of {participants} model participants completed in {report.seconds:.1f} s")
        log.info("%d of %d completed in %.1f s", report.completed, participants, report.seconds)
        for failed in report.failed[:10]:
            console.print(f"[red]participant {failed.index} ({failed.participant_id}):[/] {failed.error}")
            log.info("participant %d (%s): %s", failed.index, failed.participant_id, failed.error)
        result = _fetch_results(url, secret, definition.slug)
        table = Table(title="Predicted score per condition (model participants; paper, Fig. 7)")
        for column in ("planner", "viewpoint", "n", "mean", "95% CI", "accuracy"):
            table.add_column(column)
        for c in result["conditions"]:
            ci = "–" if c["ci_low"] is None else f"[{c['ci_low']:.3f}, {c['ci_high']:.3f}]"
            table.add_row(c["planner"], c["viewpoint"], str(c["n"]), "–" if c["mean"] is None else f"{c['mean']:.3f}",
                          ci, "–" if c["accuracy"] is None else f"{c['accuracy']:.0%}")
            log.info("predicted %s/%s n=%d mean=%s", c["planner"], c["viewpoint"], c["n"], c["mean"])
        console.print(table)
        console.print(f"log: {log_path}; the dashboard shows them as the simulated series")
        if report.failed:
            raise typer.Exit(1)
