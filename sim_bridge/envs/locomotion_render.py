"""Pictures of recorded locomotion states from MuJoCo's offscreen renderer (headless: EGL).

A state is the full (qpos, qvel) a ``joint_states`` message carries; the body is put in it and
drawn from gymnasium's default camera, which follows the torso. Rendering needs an OpenGL
context without a display (MUJOCO_GL=egl, or osmesa); where none can be made, ``render_states``
raises RenderUnavailable and the caller draws something else.
"""
from __future__ import annotations

import os

import numpy as np

from sim_bridge.envs.locomotion import locomotion_spec

FRAME_WIDTH, FRAME_HEIGHT = 240, 240


class RenderUnavailable(RuntimeError):
    """No offscreen OpenGL context here (the message says why)."""


def render_states(robot: str, qpos: np.ndarray, qvel: np.ndarray, width: int = FRAME_WIDTH,
                  height: int = FRAME_HEIGHT) -> list[np.ndarray]:
    """One (height, width, 3) uint8 image per state (rows of ``qpos`` / ``qvel``)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import gymnasium  # heavy, and only needed here

    try:
        env = gymnasium.make(locomotion_spec(robot).gym_id, render_mode="rgb_array", width=width, height=height)
    except Exception as e:  # noqa: BLE001 - any GL or model failure means: no pictures here
        raise RenderUnavailable(f"{type(e).__name__}: {e}") from e
    try:
        env.reset(seed=0)
        frames = []
        for q, v in zip(np.atleast_2d(qpos), np.atleast_2d(qvel)):
            env.unwrapped.set_state(np.asarray(q, dtype=np.float64), np.asarray(v, dtype=np.float64))
            frame = env.render()
            if frame is None:
                raise RenderUnavailable("the renderer returned no image")
            frames.append(np.asarray(frame))
        return frames
    except RenderUnavailable:
        raise
    except Exception as e:  # noqa: BLE001 - a GL context that fails on first use (osmesa without its library)
        raise RenderUnavailable(f"{type(e).__name__}: {e}") from e
    finally:
        env.close()
