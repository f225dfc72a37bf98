"""``legible evaluate``: every planner in every viewpoint on held-out scenes (``planners.evaluate``),
and on the paper's hard scene (``planners.hard_scene``)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from app.cli_planners import _check_planners, _fail, _given, _parse_viewpoint
from planners.registry import PLANNER_NAMES
from robot.paths import runtime_dir

console = Console()

MAX_HARD_SCENE_OFFSET = 0.1  # m: the scenes beside the hard one, not another scene
def evaluate_command(
    episodes: int | None = typer.Option(None, help="held-out scenarios per viewpoint (default EvaluationConfig's: 20)"),
    planner: list[str] | None = typer.Option(
        None, "--planner", "-p", help=f"planners to evaluate (repeat the option; default all: {', '.join(PLANNER_NAMES)})"),
    viewpoint: list[str] | None = typer.Option(
        None, "--viewpoint",
        help="side, top or AZ,EL[,DIST] (repeat the option; default side and top; RL-Mix needs side or top)"),
    arrival_time: float | None = typer.Option(
        None, help="equal timing: the common arrival time, s (default EvaluationConfig's: 2.4, the expert's)"),
    out: Path = typer.Option(runtime_dir() / "runtime" / "evaluation.csv", "--out", "-o",
                             help="per-episode CSV; the summary goes beside it as *_summary.csv"),
    policy_seed: int | None = typer.Option(
        None, "--policy-seed", min=0,
        help="the SAC planners load seed N of their runs (data/<run>/seedN/policy.zip) instead of the shipped seed 0"),
    policy: Path | None = typer.Option(
        None, "--policy", exists=True, dir_okay=False,
        help="the SAC planners (and their RL-Mix) load this policy.zip or checkpoint.zip instead, on the dynamics "
             "of the config.json beside it: a checkpoint, or a run of another folder"),
    hard_scene: bool = typer.Option(False, "--hard-scene/--no-hard-scene",
                                    help="also the paper's hard scene: how far each planner rises over (side) and "
                                         "swings around (top) the distraction on its path, into *_hard_scene.csv"),
    hard_scene_offset: list[float] | None = typer.Option(
        None, "--hard-scene-offset",
        help="with --hard-scene: also the scene with the distraction moved this far sideways, m (repeat the option; "
             "e.g. 0.01 and -0.01: whether a planner that does not swing on the symmetric scene does beside it)"),
) -> None:
    """Every planner in every viewpoint on held-out scenarios (seeds 10000+): success, legibility
    (native and equal timing), speed."""
    from planners.evaluate import ROW_FIELDS, SUMMARY_FIELDS, EvaluationConfig, evaluate, load_planners, summary_table, write_csv

    if planner:
        _check_planners(planner)
    for view in viewpoint or ():
        _parse_viewpoint(view)
    if policy is not None and policy_seed is not None:
        raise typer.BadParameter("give --policy or --policy-seed, not both")
    if hard_scene_offset and not hard_scene:
        raise typer.BadParameter("--hard-scene-offset needs --hard-scene")
    for offset in hard_scene_offset or ():
        if not abs(offset) <= MAX_HARD_SCENE_OFFSET:
            raise typer.BadParameter(f"--hard-scene-offset {offset}: give at most {MAX_HARD_SCENE_OFFSET} m either way "
                                     "(beyond that the distraction is no longer near the straight path)")
    try:
        config = EvaluationConfig(**_given(episodes=episodes, equal_arrival_time=arrival_time,
                                           planners=tuple(planner) if planner else None,
                                           viewpoints=tuple(viewpoint) if viewpoint else None))
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None
    with console.status("loading planners..."):
        loaded, skipped = load_planners(config.planners, _seed_factory(policy_seed, policy))
    for name, why in skipped.items():
        console.print(f"[yellow]skipping {name}:[/] {why}", soft_wrap=True)
    if not loaded:
        _fail("no planner could be loaded")
    result = evaluate(config, loaded)
    for name, why in result.skipped.items():
        console.print(f"[yellow]skipped some {name} episodes:[/] {why}", soft_wrap=True)
    for row in result.rows:
        if row["error"]:
            console.print(f"[yellow]{row['planner']}, {row['viewpoint']} scene {row['seed']}: no motion within the "
                          f"limits, counted as a failure:[/] {row['error']}", soft_wrap=True)
    rows_path = write_csv(result.rows, out, ROW_FIELDS)
    summary_path = write_csv(result.summary, out.with_name(out.stem + "_summary.csv"), SUMMARY_FIELDS)
    # numbers whole, never "0.3…": a console as wide as the table, even where the terminal is not
    Console(file=console.file, width=max(console.width, 200)).print(summary_table(result.summary))
    console.print(f"[green]wrote[/] {rows_path} and {summary_path}")
    if hard_scene:
        from planners.base import make_planner
        from planners.hard_scene import HARD_SCENE_FIELDS, hard_scene_rows, hard_scene_table

        rows = hard_scene_rows(loaded, make_planner("straight"),
                               tuple(v for v in config.viewpoints if v in ("side", "top")) or ("side", "top"),
                               offsets=tuple(dict.fromkeys((0.0, *(hard_scene_offset or ())))), config=config)
        hard_path = write_csv(rows, out.with_name(out.stem + "_hard_scene.csv"), HARD_SCENE_FIELDS)
        Console(file=console.file, width=max(console.width, 160)).print(hard_scene_table(rows))
        console.print(f"[green]wrote[/] {hard_path}")


def _seed_factory(seed: int | None, policy: Path | None = None):
    """make_planner, with the SAC planners on seed ``seed`` of their runs, or on the file
    ``policy`` (both None: the shipped ones)."""
    from planners.base import make_planner
    from planners.registry import planner_class

    def factory(name: str):
        cls = planner_class(name)
        default = getattr(cls, "default_policy", None)
        if default is not None and policy is not None:
            return make_planner(name, policy_path=policy)
        if seed is None or default is None:
            return make_planner(name)
        seed_policy = Path(default).parent.parent / f"seed{seed}" / "policy.zip"
        if not seed_policy.exists():
            # the run's own training command (sac-legible's names its reward weight, ...), on this seed
            resume = cls.train_hint.replace("--seed 0", f"--seed {seed}").replace("/seed0", f"/seed{seed}") + " --resume"
            raise FileNotFoundError(f"{seed_policy} does not exist: seed {seed} of that run has not finished "
                                    f"(its checkpoint.zip, if any, resumes with `{resume}`)")
        return make_planner(name, policy_path=seed_policy)

    return factory


def register(app: typer.Typer) -> None:
    app.command("evaluate")(evaluate_command)
