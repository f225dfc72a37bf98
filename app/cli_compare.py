"""``legible compare``: a planner against a reference on the same held-out scenes (``planners.compare``)."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

console = Console()


def compare_command(
    evaluation: Path = typer.Argument(..., help="per-episode CSV from `legible evaluate --out`"),
    planner: str = typer.Option(..., "--planner", "-p", help="the planner in EVALUATION to compare"),
    against: Path | None = typer.Option(
        None, help="the reference's per-episode CSV (default EVALUATION itself), e.g. data/evaluation/expert_100.csv"),
    reference: str = typer.Option("expert", help="the reference planner in --against (e.g. the policy's RL-Mix "
                                                 "for the ablation effect)"),
    metric: str = typer.Option("legibility_to_goal_equal", help="a numeric column of the evaluation"),
    by: str | None = typer.Option(
        None, help="also split each view's pairs into --bins equal shares by a quantity of the scene: goal_x, "
                   "goal_y, distraction_x, distraction_y, goal_distance, separation (goal-distraction, in the "
                   "view's plane) or goal_distance_in_view"),
    bins: int = typer.Option(3, min=1, help="with --by: how many shares"),
    out: Path | None = typer.Option(None, "--out", "-o", help="also write the comparison (with --by: the breakdown) "
                                                              "to this CSV"),
) -> None:
    """PLANNER minus REFERENCE on METRIC, scene by scene: mean difference and its standard error per viewpoint."""
    from planners.compare import (
        BREAKDOWN_FIELDS,
        COMPARISON_FIELDS,
        ComparisonError,
        paired_comparison,
        read_evaluation,
        scene_breakdown,
    )
    from planners.evaluate import write_csv

    try:
        rows = read_evaluation(evaluation)
        reference_rows = rows if against is None else read_evaluation(against)
        comparison = paired_comparison(rows, planner, reference_rows, reference, metric)
        breakdown = scene_breakdown(rows, planner, reference_rows, reference, by, bins, metric) if by else []
    except ComparisonError as err:
        raise typer.BadParameter(str(err)) from None

    def number(value: float, sign: str = "") -> str:
        return "-" if math.isnan(value) else f"{value:{sign}.4f}"

    table = Table(title=f"{planner} minus {reference}: {metric}, paired by scene")
    for column in ("view", "pairs", "left out", "slowed", planner, reference, "difference", "SE", "success 2cm"):
        table.add_column(column, justify="left" if column == "view" else "right")
    for row in comparison:
        table.add_row(row["viewpoint"], str(row["pairs"]), str(row["unpaired"]), str(row["slowed"]),
                      number(row["planner_mean"]),
                      number(row["reference_mean"]), number(row["difference"], "+"), number(row["standard_error"]),
                      f"{100 * row['success_rate']:.0f}%")
    if comparison:
        # two seeds of one planner share its name: say which side ran which policy
        ran = ((f"{planner} (planner)", comparison[0]["planner_policy"]),
               (f"{reference} (reference)", comparison[0]["reference_policy"]))
        table.caption = "; ".join(f"{side}: {policy}" for side, policy in ran if policy) or None
    wide = Console(file=console.file, width=max(console.width, 120))
    wide.print(table)
    if breakdown:
        shares = Table(title=f"the same by {by}: {bins} equal shares of each view's pairs")
        for column in ("view", str(by), "pairs", "difference", "SE"):
            shares.add_column(column, justify="left" if column == "view" else "right")
        for row in breakdown:
            shares.add_row(row["viewpoint"], f"{row['low']:.3f} - {row['high']:.3f}", str(row["pairs"]),
                           number(row["difference"], "+"), number(row["standard_error"]))
        wide.print(shares)
    if out is not None:
        written = write_csv(breakdown, out, BREAKDOWN_FIELDS) if by else write_csv(comparison, out, COMPARISON_FIELDS)
        console.print(f"[green]wrote[/] {written}")


def register(app: typer.Typer) -> None:
    app.command("compare")(compare_command)
