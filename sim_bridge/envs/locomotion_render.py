"""Pictures of recorded locomotion states from MuJoCo's offscreen renderer (headless: EGL).

A state is the full (qpos, qvel) a ``joint_states`` message carries; the body is put in it and
drawn from the side by a camera centred on the torso's x (a fixed camera loses a hopping body
within a few hundred steps). Rendering needs an OpenGL context without a display (MUJOCO_GL=egl,
or osmesa); where none can be made, ``render_states`` raises RenderUnavailable and the caller
draws something else.
"""
from __future__ import annotations

import os

import numpy as np

from rgg_ros.tasks.mujoco_specs import mujoco_spec

FRAME_WIDTH, FRAME_HEIGHT = 240, 240
TORSO_BODY_ID = 1          # body 0 is the world; each of these models' first body is its torso (the cart)
# gymnasium's default views: distance (m) and the height the camera looks at (m)
# (the inverted pendulum: the cart on its rail and the 0.6 m pole above it)
CAMERA_DISTANCE = {"hopper": 3.0, "walker2d": 3.0, "halfcheetah": 4.0, "invertedpendulum": 2.0}
CAMERA_HEIGHT = {"hopper": 1.15, "walker2d": 1.15, "halfcheetah": 0.5, "invertedpendulum": 0.3}
CAMERA_ELEVATION = -20.0   # degrees
CAMERA_AZIMUTH = 90.0      # degrees: looking along +y, the body moving to the right


class RenderUnavailable(RuntimeError):
    """No offscreen OpenGL context here (the message says why)."""


def render_states(robot: str, qpos: np.ndarray, qvel: np.ndarray, width: int = FRAME_WIDTH,
                  height: int = FRAME_HEIGHT) -> list[np.ndarray]:
    """One (height, width, 3) uint8 image per state (rows of ``qpos`` / ``qvel``)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from sim_bridge.envs.locomotion import make_gym_env

    env = make_gym_env(mujoco_spec(robot).name)
    renderer = None
    try:
        model, data = env.unwrapped.model, env.unwrapped.data
        try:
            renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as e:  # noqa: BLE001 - any GL failure means: no pictures here
            raise RenderUnavailable(f"{type(e).__name__}: {e}") from e
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.distance, camera.elevation, camera.azimuth = CAMERA_DISTANCE[robot], CAMERA_ELEVATION, CAMERA_AZIMUTH
        frames = []
        for q, v in zip(np.atleast_2d(qpos), np.atleast_2d(qvel)):
            data.qpos[:], data.qvel[:] = q, v
            mujoco.mj_forward(model, data)
            camera.lookat[:] = (data.xpos[TORSO_BODY_ID][0], 0.0, CAMERA_HEIGHT[robot])
            renderer.update_scene(data, camera=camera)
            frames.append(np.array(renderer.render()))
        return frames
    finally:
        if renderer is not None:
            renderer.close()
        env.close()
