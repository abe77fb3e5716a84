"""Offscreen videos with MuJoCo's own renderer (mjr_render) and cameras that follow the robots.

Headless by construction: the renderer makes its own EGL context (or OSMesa with MUJOCO_GL=osmesa), so no
display is needed. Frames are written as H.264 (MPEG-4 part 2 where the FFmpeg build has no H.264
encoder) with PyAV.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

TILE_WIDTH, TILE_HEIGHT = 320, 240


def require_video_support() -> None:
    """Raise UsageError (one line, before any env or run folder exists) when PyAV is not installed."""
    import importlib.util

    from hiercpg.cli import UsageError

    if importlib.util.find_spec("av") is None:
        raise UsageError("--video needs PyAV: pip install -e '.[video]'")


def _encoder() -> str:
    import av

    for codec in ("libx264", "h264", "mpeg4"):
        try:
            av.codec.Codec(codec, "w")
            return codec
        except Exception:  # the codec is missing from this FFmpeg build
            continue
    raise RuntimeError("no video encoder (libx264, h264 or mpeg4) in this PyAV build")


class Mp4Writer:
    """RGB frames -> an mp4 file."""

    def __init__(self, path: str | Path, fps: int, width: int, height: int) -> None:
        import av

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.container = av.open(str(self.path), mode="w")
        self.stream = self.container.add_stream(_encoder(), rate=fps)
        self.stream.width, self.stream.height = width, height
        self.stream.pix_fmt = "yuv420p"
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        for packet in self.stream.encode(frame):
            self.container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and close the file."""
        for packet in self.stream.encode():
            self.container.mux(packet)
        self.container.close()


NEAR_CLIP_M, FAR_CLIP_M = 0.01, 100.0


class TiledRenderer:
    """Renders several MjData of one model into a grid (2 columns) of views that follow each trunk."""

    def __init__(self, model: mujoco.MjModel, count: int) -> None:
        if os.environ.get("MUJOCO_GL", "egl").lower() == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.egl import GLContext
        self.columns, self.rows = min(count, 2), (count + 1) // 2
        self.width, self.height = TILE_WIDTH * self.columns, TILE_HEIGHT * self.rows
        self.context = GLContext(TILE_WIDTH, TILE_HEIGHT)
        self.context.make_current()
        model.vis.headlight.ambient[:] = 0.35
        model.vis.headlight.diffuse[:] = 0.7
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, TILE_WIDTH)
        model.vis.global_.offheight = max(model.vis.global_.offheight, TILE_HEIGHT)
        # Clip planes are fractions of the model's extent, which the parked terrain boxes (far below) inflate
        # to hundreds of metres: pin them to 1 cm and 100 m, or everything near the camera is clipped.
        model.vis.map.znear = NEAR_CLIP_M / model.stat.extent
        model.vis.map.zfar = FAR_CLIP_M / model.stat.extent
        self.model = model
        self.trunk = model.body("trunk").id if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk") >= 0 else 1
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.viewport = mujoco.MjrRect(0, 0, TILE_WIDTH, TILE_HEIGHT)
        self.tile = np.zeros((TILE_HEIGHT, TILE_WIDTH, 3), dtype=np.uint8)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 1.6, 140.0, -20.0

    def render(
        self, datas: list[mujoco.MjData], labels: list[str] | None = None, geom_sizes: np.ndarray | None = None
    ) -> np.ndarray:
        """One frame: each MjData in its tile, with its label (if given) in the tile's top-left corner and its
        own geom sizes (count, ngeom, 3; if given)."""
        self.context.make_current()
        grid = np.zeros((self.height, self.width, 3), dtype=np.uint8)
        for k, data in enumerate(datas):
            if geom_sizes is not None:
                self.model.geom_size[:] = geom_sizes[k]
            self.camera.lookat[:] = data.xpos[self.trunk]
            mujoco.mjv_updateScene(
                self.model, data, self.option, self.perturb, self.camera, mujoco.mjtCatBit.mjCAT_ALL, self.scene
            )
            mujoco.mjr_render(self.viewport, self.scene, self.mjr)
            if labels:
                mujoco.mjr_overlay(
                    mujoco.mjtFont.mjFONT_NORMAL,
                    mujoco.mjtGridPos.mjGRID_TOPLEFT,
                    self.viewport,
                    labels[k],
                    "",
                    self.mjr,
                )
            mujoco.mjr_readPixels(self.tile, None, self.viewport, self.mjr)
            row, col = divmod(k, self.columns)
            grid[TILE_HEIGHT * row : TILE_HEIGHT * (row + 1), TILE_WIDTH * col : TILE_WIDTH * (col + 1)] = self.tile[
                ::-1
            ]
        return grid

    def close(self) -> None:
        self.mjr.free()
        self.context.free()


class MjDataRecorder:
    """A clip of one CPU MjData (sim-to-sim): capture() renders every `every`-th call."""

    def __init__(self, path: str | Path, model: mujoco.MjModel, fps: int, every: int) -> None:
        self.renderer = TiledRenderer(model, 1)
        self.writer = Mp4Writer(path, fps, self.renderer.width, self.renderer.height)
        self.every = max(1, every)

    def capture(self, data: mujoco.MjData, step: int) -> None:
        if step % self.every == 0:
            self.writer.write(self.renderer.render([data]))

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()


class EnvRecorder:
    """Clips of a few worlds of a LeggedEnv, tiled; env.step calls after_step(env).

    The recorded worlds' state is copied from the device into CPU MjData copies of the env's model
    (their terrain boxes included), so rendering never touches the warp simulation.
    """

    def __init__(
        self,
        env,
        folder: str | Path,
        robots: int = 4,
        fps: int = 50,
        every_steps: int = 0,
        length_steps: int = 200,
        name: str = "video",
    ) -> None:
        self.folder = Path(folder)
        self.robots = list(range(min(robots, env.num_envs)))
        self.stride = max(1, round(1.0 / (fps * env.dt)))
        self.fps, self.every_steps, self.length_steps, self.name = fps, every_steps, length_steps, name
        self.model = env.sim.mj_model
        self.datas = [mujoco.MjData(self.model) for _ in self.robots]
        self.terrain_geoms = [g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == 0]
        self.renderer: TiledRenderer | None = None
        self.clip: Mp4Writer | None = None
        self.clip_start = 0
        self.written: list[Path] = []
        self.geom_sizes: np.ndarray | None = None
        """Each recorded world's geom sizes (its terrain boxes' lengths), where they differ per world."""
        self.resets = [0] * len(self.robots)
        """Episodes of each recorded robot that ended (falls and time-outs) since its clip began."""

    def after_step(self, env) -> None:
        """every_steps = 0 records one clip from the first step; otherwise a clip starts every every_steps."""
        step = env.total_steps
        due = not self.written if self.every_steps <= 0 else (step - 1) % self.every_steps == 0
        if self.clip is None and due:
            self.renderer = self.renderer or TiledRenderer(self.model, len(self.robots))
            filename = f"{self.name}.mp4" if self.every_steps <= 0 else f"{self.name}_{step:08d}.mp4"
            self.clip = Mp4Writer(self.folder / filename, self.fps, self.renderer.width, self.renderer.height)
            self.clip_start = step
            self.resets = [0] * len(self.robots)
        if self.clip is None:
            return
        # Counted only while a clip records: between clips (training) the recorder reads nothing back.
        ended = (env.episode_length_buf[self.robots] == 0).tolist()
        self.resets = [count + int(e) for count, e in zip(self.resets, ended, strict=True)]
        if (step - self.clip_start) % self.stride == 0:
            self.copy_state(env)
            self.clip.write(self.renderer.render(self.datas, self.labels(env), self.geom_sizes))
        if step - self.clip_start + 1 >= self.length_steps:
            self.finish_clip()

    def copy_state(self, env) -> None:
        """The recorded worlds' poses and their own terrain boxes, from the device into the CPU MjData copies."""
        qpos = env.sim.qpos[self.robots].cpu().numpy()
        boxes = env.sim.geom_xpos[self.robots][:, self.terrain_geoms].cpu().numpy()
        for k, data in enumerate(self.datas):
            data.qpos[:] = qpos[k]
            mujoco.mj_kinematics(self.model, data)
            data.geom_xpos[self.terrain_geoms] = boxes[k]
        sizes = env.sim.per_world_model_fields(env.terrain.per_world_model_fields).get("geom_size")
        if sizes is not None:  # the boxes' lengths differ per world; the viewer shows robot 0's
            self.geom_sizes = sizes[self.robots].cpu().numpy()
            self.model.geom_size[:] = self.geom_sizes[0]

    def labels(self, env) -> list[str]:
        """Per tile: commanded and actual forward speed, terrain (type and level) where there is a curriculum,
        and how many of the robot's episodes ended."""
        vx_cmd = env.commands[self.robots, 0].tolist()
        vx = env.state.base_lin_vel_b[self.robots, 0].tolist()
        lines = []
        for k, robot in enumerate(self.robots):
            where = f"  {env.terrain.describe(robot)}".rstrip()
            lines.append(f"vx {vx[k]:.2f}/{vx_cmd[k]:.2f} m/s{where}  resets {self.resets[k]}")
        return lines

    def finish_clip(self) -> None:
        if self.clip is not None:
            self.clip.close()
            self.written.append(self.clip.path)
            print(f"hiercpg: wrote {self.clip.path} ({self.clip.frames} frames)", flush=True)
            self.clip = None

    def close(self) -> None:
        self.finish_clip()
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
