"""The picture of a recorded locomotion episode: a filmstrip of the executed body (MuJoCo's
offscreen renderer) above plots of planned against executed torso height and joint angles.

Each drawn plan starts at the step it was planned from and runs over its horizon, one segment
per planned transition, coloured by the plan's attribution where the planner had a gap predictor;
otherwise by its first-step error: how far the executed next state (joint angles and velocities)
landed from the plan's knot 1 (RMS over the joints). Where no OpenGL context can be made, the
plots are drawn alone.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rgg_ros.bags.locomotion_reader import LocomotionBag

FILMSTRIP_FRAMES = 8
PLAN_EVERY = 10            # draw every this-many-th plan: a plan per step would hide the execution
PLAN_LINE_WIDTH = 1.2
EXECUTED_COLOR = "black"
COLORMAP = "viridis"
COLOR_RANGE_PERCENTILES = (2, 98)
ROOT_Z = "root_z"


def first_step_errors(bag: LocomotionBag) -> dict[int, float]:
    """Per plan (by stamp): RMS of executed minus planned joint angles and velocities at knot 1."""
    index = {s: i for i, s in enumerate(bag.state_stamps_ns.tolist())}
    names = list(bag.joint_names)
    errors = {}
    for plan in bag.plans:
        t = index.get(plan.stamp_ns)
        if t is None or t + 1 >= len(bag.qpos) or len(plan.positions) < 2:
            continue
        cols = [names.index(j) for j in plan.joint_names if j in names]
        if len(cols) != len(plan.joint_names):
            continue
        diff = np.concatenate([bag.qpos[t + 1, cols] - plan.positions[1], bag.qvel[t + 1, cols] - plan.velocities[1]])
        errors[plan.stamp_ns] = float(np.sqrt(np.mean(diff ** 2)))
    return errors


def _filmstrip(robot: str, bag: LocomotionBag):
    """(frames, steps) or (None, reason) where rendering is unavailable."""
    from sim_bridge.envs.locomotion_render import RenderUnavailable, render_states

    steps = np.unique(np.linspace(0, len(bag.qpos) - 1, FILMSTRIP_FRAMES).round().astype(int))
    try:
        return render_states(robot, bag.qpos[steps], bag.qvel[steps]), steps
    except RenderUnavailable as e:
        return None, str(e)


def draw_locomotion_episode(bag: LocomotionBag, robot: str, path: str | Path, title: str = "") -> tuple[Path, str]:
    """Draw the bag's (first) episode; returns the PNG's path and what the plans are coloured by."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    path = Path(path)
    if len(bag.qpos) == 0:
        raise ValueError("the bag holds no joint_states: nothing to draw")
    frames, steps = _filmstrip(robot, bag)
    joints = list(bag.plans[0].joint_names) if bag.plans else []
    rows = 1 + len(joints)
    fig_rows = rows + (1 if frames is not None else 0)
    heights = ([2.2] if frames is not None else []) + [1.4] * rows
    fig, axes = plt.subplots(fig_rows, 1, figsize=(12, sum(heights) + 0.8), gridspec_kw={"height_ratios": heights},
                             squeeze=False)
    axes = axes[:, 0]
    if frames is not None:
        strip = np.concatenate(frames, axis=1)
        axes[0].imshow(strip)
        width = frames[0].shape[1]
        axes[0].set_xticks([width * (i + 0.5) for i in range(len(frames))], [f"step {s}" for s in steps])
        axes[0].set_yticks([])
        axes = axes[1:]

    attributed = any(p.attribution_available for p in bag.plans)
    errors = {} if attributed else first_step_errors(bag)
    colour_by = "attribution" if attributed else "first-step error (executed vs planned knot 1, RMS)"
    values = (np.concatenate([p.attribution for p in bag.plans if p.attribution is not None])
              if attributed else np.array(list(errors.values())))
    # The colour scale spans the middle of the values: a few outlying transitions would leave
    # every other plan in the scale's darkest shade.
    lo, hi = (float(np.percentile(values, COLOR_RANGE_PERCENTILES[0])),
              float(np.percentile(values, COLOR_RANGE_PERCENTILES[1]))) if values.size else (0.0, 1.0)
    norm = plt.Normalize(lo, hi if hi > lo else lo + 1e-9)
    index = {s: i for i, s in enumerate(bag.state_stamps_ns.tolist())}
    t_exec = np.arange(len(bag.qpos))
    names = list(bag.joint_names)
    series = [(ROOT_Z, "torso height (m)")] + [(j, f"{j} angle (rad)") for j in joints]
    for ax, (name, label) in zip(axes, series):
        if name in names:
            ax.plot(t_exec, bag.qpos[:, names.index(name)], color=EXECUTED_COLOR, lw=1.5, label="executed")
        for k, plan in enumerate(bag.plans):
            t0 = index.get(plan.stamp_ns)
            if t0 is None or k % PLAN_EVERY:
                continue
            if name == ROOT_Z:
                if plan.torso is None:
                    continue
                y = plan.torso[:, 1]
            else:
                y = plan.positions[:, plan.joint_names.index(name)]
            x = t0 + np.arange(len(y))
            segments = np.stack([np.column_stack([x[:-1], y[:-1]]), np.column_stack([x[1:], y[1:]])], axis=1)
            if attributed and plan.attribution is not None and len(plan.attribution) == len(segments):
                colours = plan.attribution
            else:
                colours = np.full(len(segments), errors.get(plan.stamp_ns, lo))
            lines = LineCollection(segments, cmap=COLORMAP, norm=norm, linewidths=PLAN_LINE_WIDTH)
            lines.set_array(colours)
            ax.add_collection(lines)
        ax.set_ylabel(label, fontsize=8)
        ax.autoscale_view()
    axes[-1].set_xlabel("control step")
    axes[0].legend(loc="upper right", fontsize=8)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=COLORMAP), ax=list(axes), label=colour_by, shrink=0.8,
                 extend="both")
    note = "" if frames is not None else f" (no filmstrip: {steps})"
    fig.suptitle(f"{title or f'{robot}: executed (black) and every {PLAN_EVERY}th plan'}; plans coloured by "
                 f"{colour_by}{note}", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path, colour_by
