"""The report's PNG figures: Fig. 5 (SAC learning curves, mean +- SD over seeds, one line per run
family) and Fig. 7 as the model participants predict it (mean score per planner and view, 95% CI)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLORS = ("#1f5fbf", "#d9822b", "#2a9d5b", "#9b4dca", "#c0392b")
VIEW_COLORS = {"side": "#1f5fbf", "top": "#d9822b"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def learning_curves_figure(families: dict[str, dict[str, list[dict[str, float]]]], out: Path) -> Path:
    """Return and success rate (2 cm) against environment steps, mean +- SD over each family's
    seeds (``planners.curves.aggregate``)."""
    from planners.curves import aggregate

    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.2, 6.4), sharex=True)
    for (label, curves), color in zip(families.items(), COLORS, strict=False):
        for ax, column in ((axes[0], "mean_return"), (axes[1], "success_rate")):
            steps, mean, sd, counts = aggregate(curves, column)
            ax.plot(steps, mean, color=color, label=f"{label}, {len(curves)} seed(s)" if ax is axes[0] else None)
            ax.fill_between(steps, mean - sd, mean + sd, color=color, alpha=0.2, linewidth=0)
    axes[0].set_ylabel("episode return")
    axes[1].set_ylabel("success rate (2 cm)")
    axes[1].set_ylim(-0.02, 1.02)
    axes[1].set_xlabel("environment steps")
    axes[0].set_title("Fig. 5: SAC learning curves, mean ± SD over seeds")
    axes[0].legend(fontsize=7, loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def predicted_fig7(study: dict, out: Path, paper_marks: dict[tuple[str, str], float] | None = None) -> Path:
    """Bars: the model participants' mean score per planner and view, with the 95% CI the
    server computed (its method named in the caption); ``paper_marks`` are the paper's numbers."""
    plt = _pyplot()
    conditions = study["simulation"]["results"]["conditions"]
    planners, views = study["planners"], study["viewpoints"]
    width = 0.8 / len(views)
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    x = np.arange(len(planners))
    for k, view in enumerate(views):
        cells = [next(c for c in conditions if c["planner"] == p and c["viewpoint"] == view) for p in planners]
        means = np.array([c["mean"] if c["mean"] is not None else 0.0 for c in cells])
        low = np.array([c["mean"] - c["ci_low"] if c["ci_low"] is not None else 0.0 for c in cells])
        high = np.array([c["ci_high"] - c["mean"] if c["ci_high"] is not None else 0.0 for c in cells])
        positions = x - 0.4 + width * (k + 0.5)
        ax.bar(positions, means, width * 0.92, yerr=[low, high], capsize=3,
               color=VIEW_COLORS.get(view, COLORS[k % len(COLORS)]), label=view)
        for position, cell in zip(positions, cells, strict=True):
            ax.text(position, 0.02, f"n={cell['n']}", ha="center", va="bottom", fontsize=6, color="white")
            if paper_marks and (cell["planner"], view) in paper_marks:
                ax.plot([position], [paper_marks[(cell["planner"], view)]], marker="*", linestyle="none",
                        color="black", markersize=10, label="paper" if k == len(views) - 1 else None)
    ax.set_xticks(x, planners)
    ax.set_ylim(0, 1)
    ax.set_ylabel("score (Eq. 3-4)")
    ax.set_title(f"Fig. 7 predicted: {study['simulation']['completed']} model participants, {study['timing']} timing",
                 fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
