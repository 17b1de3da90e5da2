"""Figure of a lambda x planning-budget sweep: score and artifact rate against candidate plans."""
from __future__ import annotations

from pathlib import Path

from sim_bridge.envs.drawing import new_figure, save_figure


def plot_sweep(summary: dict, path: str | Path) -> Path:
    fig, (ax_score, ax_art) = new_figure(2, size=4.5)
    lambdas = sorted({p["lambda"] for p in summary["points"]})
    for lam in lambdas:
        pts = sorted((p for p in summary["points"] if p["lambda"] == lam), key=lambda p: p["budget"])
        b = [p["budget"] for p in pts]
        label = f"lambda {lam:g}" + (" (RGG)" if lam == 0 else "")
        ax_score.errorbar(b, [p["score"]["mean"] for p in pts], yerr=[p["score"]["se"] for p in pts],
                          marker="o", capsize=3, label=label)
        ax_art.plot(b, [100 * p["artifact_rate"] for p in pts], marker="o", label=label)
    for ax, ylabel in ((ax_score, "score (D4RL-normalized)"), (ax_art, "plans crossing a wall (%)")):
        ax.set_xlabel("candidate plans per episode")
        ax.set_ylabel(ylabel)
        ax.set_xscale("log", base=2)
        ax.grid(alpha=0.3)
    ax_score.legend(fontsize=7)
    title = f"RGG+ on {summary['env']}{' Multi2D' if summary['multi_task'] else ''}" \
            f"{' strict walls' if summary['strict_walls'] else ''}, {summary['episodes']} episodes"
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    return Path(path)
