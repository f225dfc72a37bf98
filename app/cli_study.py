"""``legible serve`` (the study web app) and ``legible clips build`` (its clip catalogue)."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from robot.paths import runtime_dir

console = Console()

STUDY_OPTION = typer.Option(
    None, "--study", help="study file (TOML or JSON); default: the paper's study (8 trials per participant, 32 study clips)")
DATA_OPTION = typer.Option(runtime_dir(), "--data-dir", help="where the database (SQLite), the clips and the token live")


def _definition(study: Path | None, repetitions: int | None = None):
    from study.definition import StudyDefinitionError, load_study

    try:
        definition = load_study(study)
    except StudyDefinitionError as err:
        raise typer.BadParameter(str(err), param_hint="--study") from None
    if repetitions is not None:
        if not 1 <= repetitions <= 50:
            raise typer.BadParameter("must lie in [1, 50]", param_hint="--repetitions")
        definition = replace(definition, repetitions=repetitions)
    return definition


def build_with_progress(engine, definition, clips_dir: Path, force: bool = False, planners: dict | None = None,
                        allow_weak: bool = False, workers: int | None = None, color_secret: str | None = None,
                        **options):
    """Render the study's missing clips with a progress bar and a line per clip (which shows in
    a log file too), each stored with the motion it shows (``study.clip_motions``); report
    planners that do not load and clips that fail their checks. ``options`` go to
    ``build_catalogue`` (``shipped_dir``). Returns the catalogue's and the motions' reports."""
    from study.clip_motions import build_catalogue_with_motions

    # color_secret: the deployment's (Settings.resolve_color_secret, beside the token); None
    # draws a fresh one for this build.

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, transient=False) as progress:
        task = progress.add_task("checking the clip catalogue", total=None)

        def on_progress(done: int, total: int, text: str) -> None:
            progress.update(task, completed=done, total=total, description=f"rendering clips {done}/{total}")
            progress.console.print(text, soft_wrap=True, markup=False, highlight=False)

        def on_missing(err) -> None:
            progress.console.print(f"[yellow]skipping planner {err.planner}[/]: it does not load ({err.reason}).\n"
                                   f"  To produce it: {err.hint}")

        report, motions = build_catalogue_with_motions(
            engine, definition, clips_dir, planners=planners, force=force, on_progress=on_progress,
            on_missing=on_missing, color_secret=color_secret, allow_weak=allow_weak, workers=workers, **options)
        progress.update(task, description="clip catalogue ready", completed=len(report.built),
                        total=max(len(report.built), 1))
    console.print(f"clips: {len(report.built) - len(report.shipped)} rendered, {len(report.shipped)} from the "
                  f"shipped clips, {len(report.reused)} reused, under {clips_dir}")
    if motions.planned_again:
        console.print(f"motions: {motions.planned_again} shipped clip(s) came without their trajectory; planned again "
                      "for model participants (same planners and code, by the shipped fingerprint)")
    if motions.missing:
        console.print(f"[yellow]{len(motions.missing)} clip(s) have no stored motion[/] (built before motions were "
                      "kept with the clips), so model participants cannot watch them: `legible clips build --force` "
                      "renders them again. " + "; ".join(motions.missing[:5]))
    if report.refused:
        console.print(f"[red]{len(report.refused)} clip(s) refused[/] (they fail the clip checks; "
                      "`legible clips build --allow-weak` keeps them): " + "; ".join(report.refused))
    elif report.weak:
        console.print(f"[yellow]{len(report.weak)} weak clip(s) kept (--allow-weak):[/] " + "; ".join(report.weak))
    return report, motions


def _settings(data_dir: Path, **changes):
    """The service's settings: the environment (DATABASE_URL, LEGIBLE_*), then the options."""
    from app.api import Settings

    return Settings(data_dir=data_dir, **changes)


def _private_files() -> None:
    """Everything this process writes (database, clips, secrets) is readable by its owner only."""
    os.umask(0o077)


def _serve_one(app_, host: str, port: int, url: str) -> None:
    """One uvicorn process; says "listening on URL" once the socket is bound."""
    import asyncio

    import uvicorn

    config = uvicorn.Config(app_, host=host, port=port, log_level="warning", access_log=False, timeout_keep_alive=30)
    server = uvicorn.Server(config)

    async def run() -> None:
        task = asyncio.create_task(server.serve())
        while not server.started and not task.done():
            await asyncio.sleep(0.05)
        if server.started:
            console.print(f"listening on {url}", soft_wrap=True)
        await task

    # uvicorn's own run() picks uvloop this way; serving through our own loop must ask for it.
    with asyncio.Runner(loop_factory=config.get_loop_factory()) as runner:
        runner.run(run())


def _serve_workers(settings, host: str, port: int, workers: int, url: str) -> None:
    """Several uvicorn worker processes; each builds the app from the environment, which carries
    the settings (token and colour secret included, so no worker generates its own)."""
    import uvicorn

    env = {"LEGIBLE_DATA_DIR": str(settings.data_dir), "LEGIBLE_DEFAULT_STUDY": settings.default_study,
           "LEGIBLE_STUDY_TOKEN": settings.resolve_token(), "LEGIBLE_COLOR_SECRET": settings.resolve_color_secret(),
           "LEGIBLE_SESSION_RATE_LIMIT": settings.session_rate_limit, "DATABASE_URL": settings.resolved_database_url()}
    if settings.database_schema:
        env["LEGIBLE_DATABASE_SCHEMA"] = settings.database_schema
    os.environ.update(env)
    console.print(f"listening on {url} ({workers} worker processes)", soft_wrap=True)
    uvicorn.run("app.api.main:app_from_environment", factory=True, host=host, port=port, workers=workers,
                log_level="warning", access_log=False, timeout_keep_alive=30)


def register(app: typer.Typer) -> None:
    from app import cli_simulate

    cli_simulate.register(app)  # legible study simulate: model participants through the running service
    clips = typer.Typer(help="The study's clip catalogue.", no_args_is_help=True)
    app.add_typer(clips, name="clips")

    @clips.command("build")
    def clips_build(
        study: Path = STUDY_OPTION, data_dir: Path = DATA_OPTION,
        repetitions: int = typer.Option(None, help="trials per condition per participant (each on a counterbalanced "
                                                   "scenario variant); default: the study file's"),
        force: bool = typer.Option(False, help="render every clip again (old clips stay for old participants)"),
        allow_weak: bool = typer.Option(False, "--allow-weak", help="keep clips that fail the checks (an object hidden "
                                        "before the arm arrives, a scene with an expert-vs-straight gap below the "
                                        "study's minimum), with a warning, instead of refusing them"),
        workers: int = typer.Option(None, min=1, help="render processes (default: one per core)"),
    ) -> None:
        """Render the study's clip set under opaque ids: every condition (default: Expert, BC, SAC, RL-Mix x side,
        top) on every scenario variant, plus the practice clip and the attention check."""
        from study.db import describe_url, make_engine

        _private_files()
        definition = _definition(study, repetitions)
        settings = _settings(data_dir)
        engine = make_engine(settings.resolved_database_url(), settings.database_schema, data_dir,
                             sqlite_synchronous=settings.sqlite_synchronous)
        report, _ = build_with_progress(engine, definition, settings.clips_dir, force=force, allow_weak=allow_weak,
                                     workers=workers, color_secret=settings.resolve_color_secret())
        console.print(f"study {definition.slug!r} in {describe_url(settings.resolved_database_url())}")
        if report.missing:
            console.print(f"[red]{len(report.missing)} planner(s) missing:[/] " + ", ".join(report.missing))
        if report.missing or report.refused:
            raise typer.Exit(1)

    @app.command("serve")
    def serve(
        host: str = typer.Option("127.0.0.1", help="interface to listen on (0.0.0.0: every interface)"),
        port: int = typer.Option(8000, min=1, max=65535),
        study: Path = STUDY_OPTION, data_dir: Path = DATA_OPTION,
        strict: bool = typer.Option(False, help="refuse to start while any planner's clips are missing"),
        build: bool = typer.Option(True, help="render missing clips before serving"),
        workers: int = typer.Option(1, min=1, max=64, help="worker processes (more than one needs PostgreSQL: "
                                                            "set DATABASE_URL)"),
    ) -> None:
        """Serve the human study: participant pages, researcher dashboard, export.

        On first start it renders the study's clips from the shipped planners; later starts reuse them.
        """
        from app.api import create_app
        from study.db import describe_url, is_sqlite, make_engine

        _private_files()
        definition = _definition(study)
        settings = _settings(data_dir, default_study=definition.slug)
        url = settings.resolved_database_url()
        if workers > 1 and is_sqlite(url):
            console.print(f"[red]not serving:[/] --workers {workers} needs PostgreSQL: SQLite takes one writing "
                          "process at a time, so extra workers would only queue on its lock. Set DATABASE_URL "
                          "to a PostgreSQL database, or serve with one worker.")
            raise typer.Exit(2)
        engine = make_engine(url, settings.database_schema, data_dir, sqlite_synchronous=settings.sqlite_synchronous)
        console.print(f"database: {describe_url(url)}")
        if build:
            build_with_progress(engine, definition, settings.clips_dir, color_secret=settings.resolve_color_secret())
        from sqlmodel import Session

        from study.catalogue import ensure_study
        from study.service import active_clips

        with Session(engine) as session:
            built = active_clips(session, ensure_study(session, definition))
        main_planners = {c.planner for c in built if c.role == "main"}
        absent = [p for p in definition.planners if p not in main_planners]
        if absent:
            from study.planner_loading import planner_hint

            console.print(f"[yellow]no clips for planner(s) {', '.join(absent)}[/]; participants get the other "
                          "conditions only. " + " ".join(f"{p}: {planner_hint(p)}." for p in absent))
            if strict or not main_planners:
                console.print("[red]not serving:[/] " + ("--strict is set" if main_planners else "no study clip could be built"))
                raise typer.Exit(1)
        base = f"http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{port}"
        token = settings.resolve_token()
        console.print(f"participants: [bold]{base}/study/{definition.slug}[/]  (Prolific: append "
                      "?PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}})", soft_wrap=True)
        if settings.token_generated:  # the only time the full token goes to the log
            console.print(f"[bold]generated the researcher token[/] and stored it in {settings.token_path}")
            console.print(f"researcher:   [bold]{base}/researcher?token={token}[/]", soft_wrap=True)
        else:
            console.print(f"researcher:   {base}/researcher?token=TOKEN  (the token is in {settings.token_path}"
                          f"{' or LEGIBLE_STUDY_TOKEN' if not settings.token_path.exists() else ''})", soft_wrap=True)
        if workers > 1:
            engine.dispose()
            _serve_workers(settings, host, port, workers, base)
        else:
            _serve_one(create_app(settings, engine), host, port, base)
