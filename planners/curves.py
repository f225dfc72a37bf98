"""Learning curves across seeds: the paper's Fig. 5 (mean +- SD of return and success rate
against environment steps), from the ``curve.csv`` each SAC run writes."""

from __future__ import annotations

import csv
import math
import textwrap
from pathlib import Path

import numpy as np

from planners.sac_runs import DATA, describe_training, recorded_env, recorded_settings
from robot.env import EnvConfig

DEFAULT_CURVES_ROOT = DATA / "sac-v1"  # the shipped runs of the paper's `sac`: seed*/curve.csv


def load_curves(root: Path = DEFAULT_CURVES_ROOT) -> dict[str, list[dict[str, float]]]:
    curves = {}
    for path in sorted(root.glob("seed*/curve.csv")):
        # A column a run's older rows lack (its evaluations before the column existed) reads NaN.
        rows = [{k: float(v) if v not in ("", None) else math.nan for k, v in row.items()}
                for row in csv.DictReader(path.open())]
        if rows:
            curves[path.parent.name] = rows
    return curves


def learning_curves_title(root: Path, curves: dict[str, list[dict[str, float]]], width: int = 64) -> str:
    """The figure's title: the env the runs under ``root`` trained on and what they were rewarded
    for (each run's config.json), the seed count, and how far every seed got where some stopped
    early; wrapped to lines of ``width`` characters so that the figure does not clip it."""
    envs = [recorded_env(root / run) or EnvConfig() for run in curves]  # no config.json: the current env
    env_ids = sorted({env.env_id for env in envs})
    trainings = sorted({describe_training(env, recorded_settings(root / run)) for env, run in zip(envs, curves, strict=True)})
    title = f"SAC on {' and '.join(env_ids)} ({'; '.join(trainings)}), mean ± SD over {len(curves)} seed(s)"
    # A seed that stopped early (resume it to fill the curve); a gap inside a run (a resume's
    # refill counts as steps, so the evaluation after it falls on another step) is not one.
    last_steps = [int(rows[-1]["timesteps"]) for rows in curves.values()]
    if min(last_steps) < max(last_steps):
        title += f" (all {len(curves)} up to {min(last_steps) // 1000}K steps, fewer beyond)"
    for step, source in sorted(set(started_from(root, curves).values())):
        title += f"; continued at {step // 1000}K from {source} (the curve before is that run's)"
    return textwrap.fill(title, width)


def started_from(root: Path, curves: dict[str, list[dict[str, float]]]) -> dict[str, tuple[int, str]]:
    """Each run under ``root`` that began from another run's checkpoint (``--start-from``):
    (the step it began at, the source's folder of runs), from its ``config.json``. Its curve up
    to that step is the source's (``keep_curve_rows``)."""
    out = {}
    for run in curves:
        began = recorded_settings(root / run).get("started_from")
        if isinstance(began, dict) and "timesteps" in began:
            out[run] = (int(began["timesteps"]), str(Path(str(began.get("folder", "?"))).parent))
    return out


def steps_to_target(rows: list[dict[str, float]], target: float = 0.95,
                    column: str = "success_rate") -> tuple[int, float] | None:
    """(steps, wall minutes) of the first evaluation from which ``column`` stays >= ``target``
    to the end of the run; None if the run never gets there (or dips below again)."""
    for i, row in enumerate(rows):
        if all(r[column] >= target for r in rows[i:]):
            return int(row["timesteps"]), float(row["wall_minutes"])
    return None


def aggregate(curves: dict[str, list[dict[str, float]]], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Steps, mean, SD and seed count of ``column`` at the steps any seed reached."""
    steps = sorted({row["timesteps"] for rows in curves.values() for row in rows})
    means, sds, counts = [], [], []
    for step in steps:
        values = [row[column] for rows in curves.values() for row in rows if row["timesteps"] == step]
        means.append(np.mean(values))
        sds.append(np.std(values))
        counts.append(len(values))
    return np.array(steps), np.array(means), np.array(sds), np.array(counts)


def write_summary(curves, path: Path) -> Path:
    columns = ("mean_return", "success_rate", "success_rate_10cm")
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["timesteps", "seeds"] + [f"{c}_{s}" for c in columns for s in ("mean", "sd")])
        series = {c: aggregate(curves, c) for c in columns}
        steps, _, _, counts = series[columns[0]]
        for i, step in enumerate(steps):
            writer.writerow([int(step), int(counts[i])] + [f"{series[c][k][i]:.4f}" for c in columns for k in (1, 2)])
    return path


def plot_learning_curves(root: Path = DEFAULT_CURVES_ROOT, out: Path | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = load_curves(root)
    if not curves:
        raise FileNotFoundError(f"no learning curves under {root}/seed*/curve.csv; train with `legible train sac`")
    out = out or root / "learning_curves.png"
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True)
    steps, _, _, _ = aggregate(curves, "mean_return")  # every column shares the steps
    for ax, column, label in ((axes[0], "mean_return", "episode return"),
                              (axes[1], "success_rate", "success rate (2 cm)")):
        _, mean, sd, _ = aggregate(curves, column)
        ax.plot(steps, mean, color="#1f5fbf")
        ax.fill_between(steps, mean - sd, mean + sd, color="#1f5fbf", alpha=0.25, linewidth=0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    _, mean, sd, _ = aggregate(curves, "success_rate_10cm")
    axes[1].plot(steps, mean, color="#d9822b", linestyle="--", label="within 10 cm (paper's code)")
    axes[1].legend(loc="lower right")
    axes[1].set_ylim(-0.02, 1.02)
    for step in sorted({step for step, _ in started_from(root, curves).values()}):
        for ax in axes:  # where the runs began from another's checkpoint
            ax.axvline(step, color="0.4", linestyle=":", linewidth=1)
    axes[1].set_xlabel("environment steps")
    axes[0].set_title(learning_curves_title(root, curves))
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    write_summary(curves, out.with_suffix(".csv"))
    return out
