"""Render a recorded flight offscreen to an MP4 (or a GIF): canopy, lines, trail, overlay.

The kite of scene.xml is posed at the recorded particle positions; the
canopy is drawn as two triangles per cell of particles (visual only: the
model and its hash are untouched), the lines as MuJoCo draws tendons, a
trail of the canopy's path over the last TRAIL_SECONDS fading out, and a
text overlay of time, wind speed and line force. MP4 through imageio-ffmpeg
(its own ffmpeg binary comes in the wheel); a .gif name writes a GIF.

Offscreen OpenGL: MUJOCO_GL=egl unless set (render first, before anything
imports mujoco). Shadows and multisampling are off: with software OpenGL they
cost 6x the frame time (measured: 150 -> 22 ms a 640x480 frame).
"""

from __future__ import annotations

import os
import pathlib

# MuJoCo picks its OpenGL platform when first imported: ask for the offscreen one first.
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402  (Pillow comes with matplotlib)

from kite_mj.mjcf import SCENE_XML  # noqa: E402

TRAIL_SECONDS = 8.0
CANOPY_RGBA = np.array([0.95, 0.35, 0.1, 1.0], np.float32)
TRAIL_RGBA = np.array([1.0, 1.0, 1.0, 0.9], np.float32)
SIZES = {"480p": (640, 480), "720p": (1280, 720)}


def _triangle(scene, a, b, c, rgba) -> None:
    """Append the triangle (a, b, c) to a scene: a TRIANGLE geom spans (0,0,0),
    (size0,0,0), (0,size1,0) of its frame, so a frame of columns b - a, c - a
    and the normal maps it onto a, b, c."""
    if scene.ngeom >= scene.maxgeom:
        return
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n)
    if norm < 1e-9:
        return
    mat = np.column_stack([b - a, c - a, n / norm])
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_TRIANGLE, np.ones(3), a, mat.ravel(), rgba)
    scene.ngeom += 1


def _segment(scene, a, b, width, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
    scene.ngeom += 1


def canopy_triangles(n_rows: int, n_cols: int) -> list[tuple[int, int, int]]:
    """Particle index triples covering the canopy, both faces (row-major particles)."""
    tris = []
    for r in range(n_rows - 1):
        for c in range(n_cols - 1):
            p00, p01 = r * n_cols + c, r * n_cols + c + 1
            p10, p11 = p00 + n_cols, p01 + n_cols
            for t in ((p00, p01, p11), (p00, p11, p10)):
                tris += [t, (t[0], t[2], t[1])]
    return tris


class Scene:
    """scene.xml with the kite drawn at given particle positions: canopy, lines, a fading trail and a
    line of text; one offscreen MuJoCo Renderer of width x height on `camera`. kite-mj render and the
    Gymnasium env's render_mode="rgb_array" draw through it, so both show the same scene."""

    def __init__(self, width: int = 640, height: int = 480, camera: str = "bar", n_rows: int = 2):
        model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
        model.tendon_width[:] *= 4  # drawn thicker: a 25 m line of 8 mm vanishes at this size
        model.geom_size[:, 0] = np.where(model.geom_type == mujoco.mjtGeom.mjGEOM_SPHERE, 0.08,
                                         model.geom_size[:, 0])
        model.vis.quality.offsamples = 0
        model.light_castshadow[:] = 0
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            model.camera(camera)
        except KeyError:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ValueError(f"unknown camera {camera!r}; scene.xml has {', '.join(names)}") from None
        self.model, self.camera = model, camera
        self.data = mujoco.MjData(model)
        self.reference = np.array([model.body(i).pos for i in range(1, model.nbody)])  # (P, 3) m
        self.triangles = canopy_triangles(n_rows, len(self.reference) // n_rows)
        try:
            self.renderer = mujoco.Renderer(model, height, width)
        except mujoco.FatalError as err:
            raise ValueError(f"no offscreen OpenGL ({err}); set MUJOCO_GL=egl or osmesa before starting "
                             "Python") from None

    def frame(self, positions: np.ndarray, trail: np.ndarray | None = None, text: str = "") -> np.ndarray:
        """(height, width, 3) uint8 RGB: the kite with particles at `positions` (P, 3) m, world frame,
        a trail through the points `trail` (K, 3) m (oldest first, fading out), `text` at the top left."""
        positions = np.asarray(positions, dtype=float)
        self.data.qpos[:] = (positions - self.reference).ravel()
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera)
        scene = self.renderer.scene
        for a, b, c in self.triangles:
            _triangle(scene, positions[a], positions[b], positions[c], CANOPY_RGBA)
        if trail is not None:
            for k in range(len(trail) - 1):
                fade = TRAIL_RGBA.copy()
                fade[3] *= (k + 1) / len(trail)
                _segment(scene, trail[k], trail[k + 1], 2.0, fade)
        image = Image.fromarray(self.renderer.render())
        if text:
            ImageDraw.Draw(image).text((8, 6), text, fill=(255, 255, 255))
        return np.ascontiguousarray(np.asarray(image))

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def render_flight(record: dict, out: pathlib.Path, camera: str = "bar", fps: float = 25.0, width: int = 640,
                  height: int = 480, kite_index: int = 0, max_frames: int | None = None,
                  n_rows: int = 2, progress: bool = True) -> pathlib.Path:
    """Write the flight as MP4 (or GIF if `out` ends in .gif), one frame every 1/fps s of flight."""
    out = pathlib.Path(out)
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"--out must end in .mp4 or .gif, got {out.name}")
    dt = float(record["timestep"])
    steps = int(np.asarray(record["flying"])[:, kite_index].sum())
    if steps == 0:
        raise ValueError("the record holds no flown steps")
    positions = np.asarray(record["positions"])[:steps, kite_index]
    wind = np.linalg.norm(np.asarray(record["wind"])[:steps, kite_index], axis=1)
    line_force = np.asarray(record["line_force"])[:steps, kite_index]
    centroid = positions.mean(axis=1)
    every = max(1, int(round(1.0 / (fps * dt))))
    frames = range(0, steps, every)
    if max_frames is not None:
        frames = frames[:max_frames]
    trail_steps = int(TRAIL_SECONDS / dt)
    scene = Scene(width, height, camera, n_rows)
    writer = None
    gif_frames = []
    if out.suffix.lower() == ".mp4":
        import imageio_ffmpeg

        writer = imageio_ffmpeg.write_frames(str(out), (width, height), fps=1.0 / (every * dt), codec="libx264",
                                             pix_fmt_out="yuv420p", quality=7, macro_block_size=8)
        writer.send(None)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc=f"render {out.name}", unit="frame")
    try:
        with scene:
            for step in frames:
                start = max(0, step - trail_steps)
                image = scene.frame(positions[step], centroid[start:step + 1:max(1, every // 2)],
                                    f"t {step * dt:5.1f} s   wind {wind[step]:4.1f} m/s   "
                                    f"line force {line_force[step]:6.0f} N")
                if writer is not None:
                    writer.send(image)
                else:
                    gif_frames.append(Image.fromarray(image))
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    if gif_frames:
        gif_frames[0].save(out, save_all=True, append_images=gif_frames[1:], duration=int(1000 * every * dt), loop=0)
    return out
