"""Planner commands: ``legible plan``, ``demos``, ``import-demos``, ``train bc|sac|curves`` and ``evaluate``.

One module-level function per command, so each can be imported and called (or tested) alone;
``register`` only attaches them to the ``legible`` app. The planner names come from
``planners.registry``; options left out take their defaults from the config objects
(``BCConfig``, ``SACConfig``, ``EnvConfig``, ``EvaluationConfig``), which are not restated here.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NoReturn

import typer
from rich.console import Console

from planners.registry import PLANNER_NAMES
from robot.paths import runtime_dir

console = Console()


def _fail(message: str) -> NoReturn:
    console.print(f"[red]error:[/] {message}", soft_wrap=True)
    raise typer.Exit(code=1)


def _given(**options: Any) -> dict[str, Any]:
    """The options the user gave (None = the config's default)."""
    return {name: value for name, value in options.items() if value is not None}


def _check_planners(names: list[str]) -> None:
    unknown = [p for p in names if p not in PLANNER_NAMES]
    if unknown:
        raise typer.BadParameter(f"unknown planner(s) {', '.join(unknown)}; choose from {', '.join(PLANNER_NAMES)}",
                                 param_hint="--planner")


def _parse_viewpoint(text: str):
    from robot.viewpoint import Viewpoint

    try:
        return Viewpoint.parse(text)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--viewpoint") from None


# ---------------------------------------------------------------------------------- plan
def plan_command(
    planner: str = typer.Option("expert", "--planner", "-p", help=", ".join(PLANNER_NAMES)),
    viewpoint: str = typer.Option("side", help="side, top, or 'azimuth,elevation[,distance]' (degrees, metres)"),
    seed: int | None = typer.Option(None, help="sample the scenario with this seed; default: the paper's on-the-way scene"),
    out: Path | None = typer.Option(None, "--out", "-o", help="trajectory .npz (a .json sidecar is written beside it)"),
    clip: Path | None = typer.Option(None, help="also render a clip (.mp4 or .webm) from the viewpoint"),
    width: int | None = typer.Option(None, help="clip width, a multiple of 16 (default RenderConfig's: 640)"),
    height: int | None = typer.Option(None, help="clip height, a multiple of 16 (default RenderConfig's: 480)"),
    fps: int | None = typer.Option(None, help="clip frame rate (default RenderConfig's: 30)"),
) -> None:
    """Plan one motion (within the xArm6's limits) and write its trajectory (and, with --clip, its clip)."""
    from planners.base import make_planner, supports
    from robot.legibility import legibility_score
    from robot.scenario import Scenario

    _check_planners([planner])
    view = _parse_viewpoint(viewpoint)
    scenario = Scenario.on_the_way(view) if seed is None else Scenario.sample(seed, viewpoint=view)
    try:
        with console.status(f"loading the {planner} planner..."):
            built = make_planner(planner)
    except Exception as err:  # missing artefacts, optional modules: say which and why
        _fail(f"the {planner} planner could not be loaded: {err}")
    if not supports(built, view):  # RL-Mix: only presets have an opposite
        raise typer.BadParameter(f"the {planner} planner is not defined for viewpoint {view.label} "
                                 "(rlmix tells its policy the other preset: use side or top)", param_hint="--viewpoint")
    with console.status(f"planning with {planner} for the {view.label} view..."):
        trajectory = built.plan(scenario)
    name = f"{planner}_{view.label.replace(',', '_')}_{'demo' if seed is None else seed}.npz"
    out = out or runtime_dir() / "runtime" / name
    path = trajectory.save(out)
    console.print(f"[green]wrote[/] {path} and {path.with_suffix('.json')} ({len(trajectory)} steps, "
                  f"{trajectory.duration:.2f} s, success={trajectory.success}, "
                  f"legibility={legibility_score(trajectory, view):.3f})", soft_wrap=True)
    retimed = trajectory.metadata.get("retimed")
    if retimed:
        console.print(f"[yellow]retimed[/] to the xArm6's limits by {retimed['by']}: peak joint speed "
                      f"{retimed['peak_joint_speed_before']:.2f} -> {retimed['peak_joint_speed_after']:.2f} rad/s, "
                      f"tool tip {retimed['peak_tool_speed_before']:.2f} -> {retimed['peak_tool_speed_after']:.2f} m/s, "
                      f"{retimed['duration_before']:.2f} -> {retimed['duration_after']:.2f} s", soft_wrap=True)
    note = trajectory.metadata.get("note")
    if note:
        console.print(f"[yellow]note:[/] {note}")
    if clip is not None:
        from robot.render import RenderConfig, render_clip

        with console.status("rendering the clip..."):
            try:
                info = render_clip(trajectory, view, clip, RenderConfig(**_given(width=width, height=height, fps=fps)),
                                   seed=seed or 0)
            except ValueError as err:
                raise typer.BadParameter(str(err), param_hint="--clip") from None
        console.print(f"[green]wrote[/] {info.path} ({info.frames} frames, {info.duration:.2f} s)")


def _focus_options(focus_fraction: float | None, focus_goal_x: str | None, focus_view: str | None) -> dict:
    """``ScenarioSampling``'s focus fields from --focus-fraction, --focus-goal-x and --focus-view
    ({} when the focus is off); raises ``ValueError`` saying what is wrong."""
    if (focus_goal_x is not None or focus_view is not None) and not focus_fraction:
        raise ValueError("--focus-goal-x and --focus-view need --focus-fraction (the focus is off without it)")
    options: dict = {}
    if focus_fraction:
        options["focus_fraction"] = focus_fraction
        if focus_goal_x is not None:
            try:
                options["focus_goal_x"] = tuple(float(x) for x in focus_goal_x.split(","))
            except ValueError:
                raise ValueError(f"--focus-goal-x is LOW,HIGH in metres, got {focus_goal_x!r}") from None
        if focus_view is not None:
            options["focus_viewpoints"] = _names(focus_view)
    return options


FOCUS_FRACTION_HELP = ("in this share of the --focus-view scenes, draw the goal's x from --focus-goal-x instead "
                       "(robot.scenario.ScenarioSampling; 0 = off)")
FOCUS_GOAL_X_HELP = "with --focus-fraction: LOW,HIGH metres of goal x (0.25,0.40: the goals nearest the base)"
FOCUS_VIEW_HELP = "with --focus-fraction: viewpoint names separated by commas (top)"


# ---------------------------------------------------------------------------------- demonstrations
def demos_command(
    out: Path | None = typer.Option(None, "--out", "-o", help="folder (default data/demos/)"),
    per_viewpoint: int | None = typer.Option(None, help="demonstrations per --viewpoint (default DemoSetConfig's: 30)"),
    viewpoint: list[str] | None = typer.Option(
        None, "--viewpoint",
        help="side, top or AZ,EL[,DIST] (repeat the option; default side and top; 'none': no fixed viewpoints)"),
    sampled: int | None = typer.Option(None, help="also this many demonstrations, each from its own viewpoint drawn "
                                                  "over azimuth and elevation (robot.viewpoint.ViewpointRange)"),
    held_out: list[str] | None = typer.Option(
        None, "--held-out", help="viewpoints the drawn ones keep away from (repeat; default the issue's four unseen ones)"),
    held_out_margin: float | None = typer.Option(None, help="least degrees between a drawn and a held-out viewing "
                                                            "direction (default 10)"),
    save_rate: float | None = typer.Option(None, help="Hz the recordings are saved at (default 250; 50 keeps every 5th sample)"),
    hard_case: bool | None = typer.Option(None, "--hard-case/--no-hard-case",
                                          help="demos 0 and 1 of each fixed viewpoint: the on-the-way scene and its swap"),
    seed: int | None = typer.Option(None, help="scenario i of the set uses seed + i (default DemoSetConfig's)"),
    focus_fraction: float | None = typer.Option(None, min=0.0, max=1.0, help=FOCUS_FRACTION_HELP),
    focus_goal_x: str | None = typer.Option(None, help=FOCUS_GOAL_X_HELP),
    focus_view: str | None = typer.Option(None, help=FOCUS_VIEW_HELP),
    resume: bool = typer.Option(False, help="keep the files already in the folder for the same scenarios"),
) -> None:
    """Record legible demonstrations with the expert optimiser (default: the paper's 30 side + 30 top)."""
    from planners.demo_set import DemoSetConfig, generate_demos
    from planners.demos import DEFAULT_DEMOS_DIR
    from robot.scenario import ScenarioSampling

    if per_viewpoint is not None and per_viewpoint < 1:
        raise typer.BadParameter("must be at least 1", param_hint="--per-viewpoint")
    views = None if viewpoint is None else tuple(v for v in viewpoint if v != "none")
    for view in (*(views or ()), *(held_out or ())):
        _parse_viewpoint(view)
    try:
        focus = _focus_options(focus_fraction, focus_goal_x, focus_view)
        config = DemoSetConfig(**_given(per_viewpoint=per_viewpoint, viewpoints=views, sampled=sampled,
                                        held_out=tuple(held_out) if held_out else None, held_out_margin=held_out_margin,
                                        save_rate=save_rate, include_hard_case=hard_case, seed=seed,
                                        sampling=ScenarioSampling(**focus) if focus else None))
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None
    out = out or DEFAULT_DEMOS_DIR
    paths = generate_demos(out, config, resume=resume)
    size = sum(p.stat().st_size for p in paths) / 1e6
    console.print(f"[green]wrote[/] {len(paths)} demonstrations ({size:.1f} MB) and index.json to {out}")


def import_demos_command(
    csv_files: list[Path] = typer.Argument(
        ..., help="recordings: time, joint1..joint6, goal_x/y/z, distraction_x/y/z, viewpoint"),
    out: Path | None = typer.Option(None, "--out", "-o", help="demo folder to add them to (default data/demos/)"),
    degrees: bool = typer.Option(False, help="the joint columns are in degrees (default radians)"),
) -> None:
    """Import real recordings (CSV, see docs/planners.md) into the demonstration library."""
    from planners.demos import DEFAULT_DEMOS_DIR, DemoError, import_recordings

    out = out or DEFAULT_DEMOS_DIR
    try:
        paths = import_recordings(csv_files, out, degrees=degrees)
    except DemoError as err:
        _fail(f"{err} (nothing was imported)")
    console.print(f"[green]imported[/] {len(paths)} recording(s) into {out}: {', '.join(p.name for p in paths)}")


# ---------------------------------------------------------------------------------- training
def train_bc_command(
    seed: int | None = typer.Option(None, help="(default BCConfig's)"),
    epochs: int | None = typer.Option(None, help="(default BCConfig's; Table II: 1000)"),
    batch_size: int | None = typer.Option(None, help="(default BCConfig's; Table II: 1708, the whole set when smaller)"),
    lr: float | None = typer.Option(None, help="Adam learning rate (default BCConfig's; Table II: 1e-3)"),
    downsample: int | None = typer.Option(None, help="keep every n-th sample of the 250 Hz demos (paper: 20)"),
    state_noise: float | None = typer.Option(None, help="rad of input noise augmentation; 0 = the paper's data"),
    noise_copies: int | None = typer.Option(None, help="noisy copies of each training pair"),
    goal_relative: bool | None = typer.Option(None, "--goal-relative/--no-goal-relative",
                                              help="also input goal and distraction seen from the tool tip "
                                                   "(default BCConfig's: on; off = Table II's 15 inputs)"),
    dagger_rounds: int | None = typer.Option(None, help="rounds of DAgger after the fit (default BCConfig's; 0 = plain BC)"),
    demos_dir: list[Path] | None = typer.Option(
        None, "--demos", help="demonstration folder (repeat for several; default data/demos/ and data/demos-views/)"),
    out: Path | None = typer.Option(None, "--out", "-o", help="model folder (default data/bc/)"),
) -> None:
    """Behaviour cloning on the demonstrations (paper Table II; docs/planners.md says what differs)."""
    from planners.bc import DEFAULT_BC_DIR, DEFAULT_TRAINING_DEMOS, BCConfig, train_bc
    from planners.demos import DemoError

    try:
        config = BCConfig(**_given(seed=seed, epochs=epochs, batch_size=batch_size, learning_rate=lr,
                                   downsample=downsample, state_noise=state_noise, noise_copies=noise_copies,
                                   goal_relative=goal_relative, dagger_rounds=dagger_rounds))
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None
    out = out or DEFAULT_BC_DIR
    try:
        model = train_bc(config=config, out_dir=out, demos_dir=demos_dir or DEFAULT_TRAINING_DEMOS)
    except DemoError as err:
        _fail(str(err))
    s = model.summary
    console.print(f"[green]trained[/] BC on {s['samples']} pairs from {s['demos']} demos in {s['train_seconds']} s: "
                  f"final loss {s['final_loss']:.4g} (standardised), RMSE {s['final_rmse_rad']:.4g} rad; wrote {out}")


def _names(text: str) -> tuple[str, ...]:
    """The names in a comma-separated CLI list, blanks dropped."""
    return tuple(name.strip() for name in text.split(",") if name.strip())


def train_sac_command(
    seed: int = typer.Option(0, help="the run's seed (default folder data/sac-v1/seedN; with the options below "
                                   "data/sac-legible/, data/sac-legible-score/ (see --legibility-progress-rule), "
                                   "data/sac-continuous/ (data/sac-continuous-score/ with the progress term) "
                                   "or data/sac/ for v0)"),
    steps: int | None = typer.Option(None, help="environment steps in total (default train_sac's: 200,000)"),
    out: Path | None = typer.Option(None, "--out", "-o", help="output folder (default: data/<kind>/seedN, see --seed)"),
    resume: bool = typer.Option(False, help="continue from the checkpoint in the output folder"),
    start_from: Path | None = typer.Option(
        None, help="begin a new run in --out from this run folder's checkpoint and replay buffer (same env and "
                   "demonstrations; the learning rate and --gamma may differ, e.g. a lower rate for a last "
                   "stretch or a longer discount)"),
    learning_rate: float | None = typer.Option(None, help="Adam learning rate (default SACConfig's; Table I: 3e-3)"),
    gamma: float | None = typer.Option(None, help="discount factor (default SACConfig's; Table I: 0.95)"),
    torque_scale: float | None = typer.Option(None, help="fraction of the effort limits an action of 1 commands"),
    start_noise: float | None = typer.Option(None, help="uniform noise (rad) on the start pose per joint"),
    max_joint_speed: float | None = typer.Option(None, help="motor no-load speed, rad/s (0 = ideal torque sources)"),
    eval_every: int | None = typer.Option(None, help="steps between learning-curve evaluations"),
    eval_episodes: int | None = typer.Option(None, help="episodes per learning-curve evaluation"),
    buffer_size: int | None = typer.Option(None, help="replay buffer transitions (default SACConfig's: 1,000,000)"),
    env_version: str = typer.Option("v1", help="v1 (the real arm's speed limits enforced), v2 (v1 with the episode's "
                                                "time observed: for --goal-precision-rule final) or v0 (motor model only)"),
    legibility_weight: float | None = typer.Option(None, help="weight of the legibility reward term (0 = Eq. 1 as published)"),
    legibility_progress_weight: float | None = typer.Option(
        None, help="weight of the legibility term paid per unit of progress (robot.reward)"),
    legibility_progress_rule: str | None = typer.Option(
        None, help="how that term pays a step: score (default; folder data/sac-legible-score/), arc (progress "
                   "along the path; data/sac-legible-arc/), trapezoid (data/sac-legible-trapezoid/) or end "
                   "(the first rule; data/sac-legible-progress/); arc-approach: as arc, the path counted only where "
                   "the tool tip comes closer to the goal than ever (data/sac-legible-arc-approach/)"),
    goal_distance_cap: float | None = typer.Option(
        None, help="cap Eq. 1's goal term at this many metres and shape the rest (robot.reward), so that a "
                   "longer path is not charged by the second; folder data/sac-legible-arc-capped/ with the arc rule"),
    goal_shaping_weight: float | None = typer.Option(
        None, help="scale the capped goal term's shaping (its pull towards the goal; 1 by default) without changing "
                   "which path is best (robot.reward)"),
    path_length_weight: float | None = typer.Option(
        None, help="charge this much per metre the tool tip travels (robot.reward; 0 = off); with the cap and the "
                   "arc rule folder data/sac-legible-arc-capped-path/ (data/sac-legible-arc-capped-pull-path/ with "
                   "--goal-shaping-weight)"),
    goal_precision_weight: float | None = typer.Option(
        None, help="pay this much a step for holding the tool tip on the goal, falling linearly to 0 at "
                   "--goal-precision-radius (robot.reward; 0 = off)"),
    goal_precision_radius: float | None = typer.Option(
        None, help="with --goal-precision-weight: metres from the goal where the bonus falls to 0 (0.03)"),
    goal_precision_rule: str | None = typer.Option(
        None, help="with --goal-precision-weight: hold (default: paid every step by the goal distance), closest "
                   "(paid once per new closest approach, so not for arriving early) or final (paid as hold over the "
                   "episode's last second only; needs --env-version v2)"),
    goal_precision_final_steps: int | None = typer.Option(
        None, min=1, help="with --goal-precision-rule final: pay over the episode's last N steps (25: 1 s)"),
    undiscounted_progress: bool = typer.Option(
        False, help="pay the progress term's step k at gamma^-k, so that its return from the start is the path's "
                    "progress integral whatever the policy's speed (robot.reward; needs --legibility-progress-weight "
                    "and an --out)"),
    undiscounted_progress_steps: int | None = typer.Option(
        None, help="with --undiscounted-progress: compensate the discount over the first N steps only (gamma^-min(k, N))"),
    continuous_views: bool = typer.Option(False, help="train on viewpoints drawn over azimuth and elevation "
                                                      "(robot.viewpoint.ViewpointRange) instead of side and top"),
    focus_fraction: float | None = typer.Option(None, min=0.0, max=1.0, help=FOCUS_FRACTION_HELP),
    focus_goal_x: str | None = typer.Option(None, help=FOCUS_GOAL_X_HELP),
    focus_view: str | None = typer.Option(None, help=FOCUS_VIEW_HELP),
    demos: Path | None = typer.Option(
        None, help="also learn from this demonstration library (e.g. data/demos-views): its side and top demos "
                   "are replayed in the env and fill --demo-fraction of every batch; default folder gets '-demos'"),
    demo_fraction: float | None = typer.Option(None, help="share of every batch drawn from the demonstrations (0.5)"),
    demo_viewpoints: str | None = typer.Option(
        None, help="which of the library's demonstrations to show: viewpoint names separated by commas (default "
                   "side,top) or 'all' (every drawn viewpoint too: for --continuous-views)"),
) -> None:
    """Soft actor-critic on LegibleReach-v1 (paper Table I; the options are for ablations; --env-version v2
    observes the time too)."""
    from dataclasses import replace

    try:
        from planners.demos import DemoError
        from planners.sac import RunFolderError, SACConfig, train_sac
        from robot.env import VERSIONS, EnvConfig
        from robot.reward import RewardConfig
        from robot.scenario import ScenarioSampling
        from robot.viewpoint import ViewpointRange
    except ImportError as err:
        _fail(f"SAC training is not available: {err}")
    try:
        if env_version not in VERSIONS:
            raise ValueError(f"--env-version must be {', '.join(VERSIONS[:-1])} or {VERSIONS[-1]}, got {env_version!r}")
        env_options = _given(torque_scale=torque_scale, start_noise=start_noise)
        if max_joint_speed is not None:
            env_options["max_joint_speed"] = max_joint_speed if max_joint_speed > 0 else None
        if goal_precision_final_steps is not None and goal_precision_rule != "final":
            raise ValueError("--goal-precision-final-steps needs --goal-precision-rule final")
        if (goal_precision_radius is not None or goal_precision_rule is not None) and not goal_precision_weight:
            raise ValueError("--goal-precision-radius and --goal-precision-rule need --goal-precision-weight "
                             "(the bonus is off without it)")
        if legibility_progress_rule is not None and not legibility_progress_weight:
            raise ValueError("--legibility-progress-rule needs --legibility-progress-weight (the term is off without it)")
        reward_options = _given(legibility_weight=legibility_weight, legibility_progress_weight=legibility_progress_weight,
                                legibility_progress_rule=legibility_progress_rule, goal_distance_cap=goal_distance_cap,
                                goal_shaping_weight=goal_shaping_weight, path_length_weight=path_length_weight,
                                progress_discount_compensation=undiscounted_progress or None,
                                progress_compensation_steps=undiscounted_progress_steps,
                                goal_precision_weight=goal_precision_weight, goal_precision_radius=goal_precision_radius,
                                goal_precision_rule=goal_precision_rule,
                                goal_precision_final_steps=goal_precision_final_steps)
        if reward_options:
            env_options["reward"] = RewardConfig(**reward_options, **_given(shaping_discount=gamma))
        sampling_options = _focus_options(focus_fraction, focus_goal_x, focus_view)
        if continuous_views:
            sampling_options["viewpoint_range"] = ViewpointRange()
        if sampling_options:
            env_options["sampling"] = ScenarioSampling(**sampling_options)
        if demo_viewpoints is not None and not demos:
            raise ValueError("--demo-viewpoints needs --demos (which library to show)")
        if demo_viewpoints is not None:
            views = None if demo_viewpoints.strip() == "all" else _names(demo_viewpoints)
            if views == ():
                raise ValueError("--demo-viewpoints names no viewpoint; give e.g. side,top or all")
            config_options: dict[str, Any] = {"demo_viewpoints": views}
        else:
            config_options = {}
        config = replace(SACConfig(), env=EnvConfig.of_version(env_version, **env_options), **config_options,
                         **_given(learning_rate=learning_rate, gamma=gamma, eval_every=eval_every, eval_episodes=eval_episodes,
                                  buffer_size=buffer_size, demo_fraction=demo_fraction,
                                  demonstrations=str(demos) if demos else None))
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None
    try:
        path = train_sac(seed=seed, out_dir=out, resume=resume, config=config, start_from=start_from,
                         **_given(steps=steps))
    except RunFolderError as err:  # the folder holds another env's run, or no usable checkpoint: nothing was written
        _fail(str(err))
    except FileNotFoundError as err:  # --resume without a checkpoint
        _fail(str(err))
    except DemoError as err:
        _fail(str(err))
    console.print(f"[green]wrote[/] {path}")


def train_curves_command(
    root: Path | None = typer.Option(None, help="folder holding seed*/curve.csv (default: the shipped data/sac-v1)"),
    out: Path | None = typer.Option(None, "--out", "-o", help="PNG to write (default ROOT/learning_curves.png)"),
) -> None:
    """Plot the SAC learning curves of all seeds (paper Fig. 5: mean +- SD of return and success)."""
    from planners.curves import DEFAULT_CURVES_ROOT, load_curves, plot_learning_curves, steps_to_target
    from planners.sac import BEST, BEST_LEGIBLE, read_best

    root = root or DEFAULT_CURVES_ROOT
    try:
        png = plot_learning_curves(root, out)
    except FileNotFoundError as err:
        _fail(str(err))
    for seed, rows in load_curves(root).items():
        reached = steps_to_target(rows)
        last = rows[-1]
        status = (f"success >= 95% from {reached[0]:,} steps on ({reached[1]:.0f} min)" if reached
                  else "success not yet >= 95% to the end")
        console.print(f"{seed}: {int(last['timesteps']):,} steps in {last['wall_minutes']:.0f} min; {status}")
        for selection, what in ((BEST, "best evaluation"), (BEST_LEGIBLE, "most legible evaluation at >= 95%")):
            best = read_best(root / seed, selection)
            if best is None:
                continue
            views = ", ".join(f"{view} {best[f'success_rate_{view}']:.0%}" for view in ("side", "top")
                              if not math.isnan(best[f"success_rate_{view}"]))
            legibility = best.get("legibility_to_goal_equal", math.nan)
            console.print(f"  {what}: {int(best['timesteps']):,} steps, success {best['success_rate']:.0%}"
                          f"{f' ({views})' if views else ''}, return {best['mean_return']:.1f}"
                          f"{'' if math.isnan(legibility) else f', legibility to goal {legibility:.3f}'}: "
                          f"{seed}/{selection.policy}")
    console.print(f"[green]wrote[/] {png} and {png.with_suffix('.csv')}")


# ---------------------------------------------------------------------------------- wiring
train_app = typer.Typer(help="Train the learned planners.", no_args_is_help=True)
train_app.command("bc")(train_bc_command)
train_app.command("sac")(train_sac_command)
train_app.command("curves")(train_curves_command)


def register(app: typer.Typer) -> None:
    app.command("plan")(plan_command)
    app.command("demos")(demos_command)
    app.command("import-demos")(import_demos_command)
    app.add_typer(train_app, name="train")
