"""Render a recorded flight offscreen (MUJOCO_GL=egl works without a screen) to a GIF."""

from __future__ import annotations

import os
import pathlib

# MuJoCo picks its OpenGL platform when first imported: ask for the offscreen one first.
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402  (Pillow comes with matplotlib)

from kite_mj.mjcf import SCENE_XML  # noqa: E402


def render_flight(record: dict, out: pathlib.Path, camera: str = "bar", fps: float = 20.0, width: int = 480,
                  height: int = 360, kite_index: int = 0, max_frames: int | None = None) -> pathlib.Path:
    """Draw the kite of scene.xml at the recorded particle positions, one frame
    every 1/fps s of flight, and write an animated GIF."""
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    model.tendon_width[:] *= 4  # drawn thicker: a 25 m line of 8 mm vanishes at this size
    model.geom_size[:, 0] = np.where(model.geom_type == mujoco.mjtGeom.mjGEOM_SPHERE, 0.15, model.geom_size[:, 0])
    try:
        model.camera(camera)
    except KeyError:
        names = [model.camera(i).name for i in range(model.ncam)]
        raise ValueError(f"unknown camera {camera!r}; scene.xml has {', '.join(names)}") from None
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    data = mujoco.MjData(model)
    dt = float(record["timestep"])
    steps = int(np.asarray(record["flying"])[:, kite_index].sum())
    if steps == 0:
        raise ValueError("the record holds no flown steps")
    positions = np.asarray(record["positions"])[:steps, kite_index]
    reference = np.array([model.body(i).pos for i in range(1, model.nbody)])
    every = max(1, int(round(1.0 / (fps * dt))))
    frames = range(0, steps, every)
    if max_frames is not None:
        frames = frames[:max_frames]
    images = []
    try:
        renderer = mujoco.Renderer(model, height, width)
    except mujoco.FatalError as err:
        raise ValueError(f"no offscreen OpenGL ({err}); set MUJOCO_GL=egl before starting Python") from None
    with renderer:
        for step in frames:
            data.qpos[:] = (positions[step] - reference).ravel()
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            images.append(Image.fromarray(renderer.render()))
    out = pathlib.Path(out)
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 * every * dt), loop=0)
    return out
