"""Figure of a lambda x planning-budget sweep: score, artifact and collision rates against
candidate plans, with unguided Diffuser (one plan) as a dashed line when the sweep has it."""
from __future__ import annotations

from pathlib import Path

from sim_bridge.envs.drawing import new_figure, save_figure

PANELS = (("score", "score (D4RL-normalized)"), ("artifact_rate", "plans crossing a wall (%)"),
          ("collision_rate", "episodes touching a wall (%)"))


def _value(point: dict, key: str) -> float:
    return point[key]["mean"] if key == "score" else 100 * point[key]


def plot_sweep(summary: dict, path: str | Path) -> Path:
    fig, axes = new_figure(len(PANELS), size=4.2)
    lambdas = sorted({p["lambda"] for p in summary["points"]})
    baseline = summary.get("baseline")
    for ax, (key, ylabel) in zip(axes, PANELS):
        for lam in lambdas:
            pts = sorted((p for p in summary["points"] if p["lambda"] == lam), key=lambda p: p["budget"])
            b = [p["budget"] for p in pts]
            label = f"lambda {lam:g}" + (" (RGG)" if lam == 0 else "")
            if key == "score":
                ax.errorbar(b, [_value(p, key) for p in pts], yerr=[p["score"]["se"] for p in pts],
                            marker="o", capsize=3, label=label)
            else:
                ax.plot(b, [_value(p, key) for p in pts], marker="o", label=label)
        if baseline is not None:
            ax.axhline(_value(baseline, key), color="0.3", ls="--", lw=1.2, label="Diffuser (1 plan)")
        ax.set_xlabel("candidate plans per episode")
        ax.set_ylabel(ylabel)
        ax.set_xscale("log", base=2)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    title = f"RGG+ on {summary['env']}{' Multi2D' if summary['multi_task'] else ''}" \
            f"{' strict walls' if summary['strict_walls'] else ''}, {summary['episodes']} episodes"
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    return Path(path)
