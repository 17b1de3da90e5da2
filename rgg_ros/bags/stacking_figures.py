"""The picture of a recorded stacking episode: a filmstrip of the executed scene (PyBullet's
TinyRenderer, software, headless) with the plan being executed drawn into each frame.

Each frame shows the arm and blocks at one control step; over it, the planned end-effector path of
the plan that step executes (forward kinematics of its planned joints, as planner_node publishes it
on ``plan``) is projected into the picture with the renderer's own view and projection matrices and
drawn with matplotlib: one segment per planned transition, coloured by the plan's attribution where
the planner had a gap predictor (one colour otherwise), a dot at each knot where the plan holds a
block; the executed end effector so far in that plan as a thin black line.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rgg_ros.bags.stacking_reader import StackingBag
from rgg_ros.interface import stacking_messages as sm

FRAME_STEPS = (0, 48, 128, 176, 256, 304, 384)   # control steps shown (the last: where the episode ended)
COLUMNS = 4
PLAN_STEPS = 128
COLORMAP = "coolwarm"
NO_ATTRIBUTION_COLOR = "deepskyblue"
EXECUTED_COLOR = "black"
PLAN_LINE_WIDTH = 2.2
HOLD_THRESHOLD = 0.5
LEGEND = ("In each frame: the end-effector path of the\nplan being executed (forward kinematics of its\n"
          "planned joints, one segment per transition),\n"
          "coloured by attribution where available;\n"
          "square: the state it was planned from;\n"
          "white dots: knots where it holds a block;\n"
          "black: the executed end effector so far.")


def _executed_end_effector(joints: np.ndarray) -> np.ndarray:
    from sim_bridge.envs.kuka_kinematics import KukaKinematics

    kin = KukaKinematics()
    try:
        return kin.end_effector_poses(joints)[0]
    finally:
        kin.close()


def frame_steps(n_states: int) -> list[int]:
    """The shown steps that the bag holds (its last state always)."""
    last = n_states - 1
    steps = sorted({min(s, last) for s in FRAME_STEPS})
    return steps


def draw_stacking_episode(bag: StackingBag, path: str | Path, title: str = "") -> tuple[Path, str]:
    """Draw the bag's (first) episode; returns the PNG's path and what the plans are coloured by.
    ValueError where the bag holds no states."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from sim_bridge.envs.kuka_render import StackingRenderer, project

    if len(bag.joints) == 0:
        raise ValueError("the bag holds no joint_states / block_poses")
    steps = frame_steps(len(bag.joints))
    by_start = {step: k for k, step in enumerate(bag.plan_steps()) if step is not None}
    colored = any(p.attribution_available for p in bag.plans)
    values = [p.attribution for p in bag.plans if p.attribution_available and p.attribution is not None]
    lo, hi = (float(np.min(np.concatenate(values))), float(np.max(np.concatenate(values)))) if values else (0.0, 1.0)
    norm = matplotlib.colors.Normalize(lo, hi if hi > lo else lo + 1e-9)
    cmap = matplotlib.colormaps[COLORMAP]
    executed = _executed_end_effector(bag.joints)
    renderer = StackingRenderer()
    rows = -(-len(steps) // COLUMNS)
    fig, axes = plt.subplots(rows, COLUMNS, figsize=(3.3 * COLUMNS, 2.75 * rows + 0.5), squeeze=False)
    fig.subplots_adjust(left=0.01, right=0.9 if colored else 0.99, top=0.9, bottom=0.02, wspace=0.03, hspace=0.12)
    try:
        for ax, t in zip(axes.flat, steps):
            image = renderer.render(bag.joints[t], bag.block_positions[t], bag.block_quaternions[t])
            ax.imshow(image)
            slot, start = plan_slot(t, len(bag.joints))
            k = by_start.get(start)
            label = f"step {t}: plan {slot + 1}" + (f" (from step {start})" if k is not None else
                                                     " missing: the arm held still")
            if k is not None:
                plan = bag.plans[k]
                if plan.end_effector is not None and len(plan.end_effector) > 1:
                    px, ok = project(plan.end_effector, renderer.camera)
                    segments = np.stack([px[:-1], px[1:]], axis=1)[ok[:-1] & ok[1:]]
                    if plan.attribution_available and plan.attribution is not None:
                        colors = cmap(norm(plan.attribution))[ok[:-1] & ok[1:]]
                    else:
                        colors = NO_ATTRIBUTION_COLOR
                    ax.add_collection(LineCollection(segments, colors=colors, linewidths=PLAN_LINE_WIDTH))
                    held = plan.positions[:, sm.N_ARM_JOINTS:].max(axis=1) > HOLD_THRESHOLD
                    ax.scatter(px[held & ok, 0], px[held & ok, 1], s=9, c="white", edgecolors="black",
                               linewidths=0.4, zorder=3)
                    ax.scatter(px[:1, 0], px[:1, 1], s=22, marker="s", c="white", edgecolors="black", zorder=3)
                run = executed[start:t + 1]
                if len(run) > 1:
                    ex, ok = project(run, renderer.camera)
                    ax.plot(ex[ok, 0], ex[ok, 1], color=EXECUTED_COLOR, linewidth=0.9)
            ax.set_title(label, fontsize=8)
            ax.set_xlim(0, image.shape[1])
            ax.set_ylim(image.shape[0], 0)
            ax.set_xticks([])
            ax.set_yticks([])
        spare = list(axes.flat)[len(steps):]
        for ax in spare:
            ax.axis("off")
        if spare:
            spare[0].text(0.05, 0.5, LEGEND, fontsize=8, va="center", ha="left", transform=spare[0].transAxes)
        if colored:
            mappable = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
            fig.colorbar(mappable, cax=fig.add_axes([0.915, 0.1, 0.012, 0.75]),
                         label="attribution per planned transition")
        colour_by = "attribution" if colored else "nothing (no gap predictor: one colour)"
        fig.suptitle(title + ("" if colored else " (attribution unavailable: plans in one colour)"), fontsize=10)
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
        return out, colour_by
    finally:
        plt.close(fig)
        renderer.close()


def plan_slot(t: int, n_states: int) -> tuple[int, int]:
    """(which plan of the episode executes step t, the step it starts at): a plan every PLAN_STEPS
    steps; the episode's last state belongs to the plan that led there."""
    slot = min(t, max(n_states - 2, 0)) // PLAN_STEPS
    return slot, slot * PLAN_STEPS
