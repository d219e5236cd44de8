"""Offscreen video of one world of an env with MuJoCo's renderer: EGL on a GPU machine, OSMesa on a
CPU machine (``MUJOCO_GL``; choose it with ``choose_gl()`` before mujoco is imported)."""
import gc
import os
import sys

import numpy as np

WIDTH, HEIGHT = 640, 360          # within MuJoCo's default offscreen buffer (640 x 480)
FRAME_EVERY = 3                   # control steps per frame: 100 Hz control -> 33 fps
CAMERA = {"distance": 2.2, "azimuth": 90.0, "elevation": -12.0}   # side view, tracking the base


def choose_gl():
    """The user's MUJOCO_GL if set, else EGL where an NVIDIA driver is present, else OSMesa."""
    if "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "egl" if os.path.exists("/dev/nvidiactl") else "osmesa"
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    return os.environ["MUJOCO_GL"]


class VideoError(RuntimeError):
    """No offscreen OpenGL or no MP4 writer; the message says what to install."""


class VideoRecorder:
    """Frames of ``model`` at given qpos, a side camera tracking ``body``; ``save`` writes an MP4."""

    def __init__(self, model, body, fps, width=WIDTH, height=HEIGHT):
        import mujoco

        gl, error = os.environ.get("MUJOCO_GL", "glfw"), None
        # a GL context that failed to start complains from its __del__ when freed: keep that quiet
        hook, sys.unraisablehook = sys.unraisablehook, lambda _: None
        try:
            try:
                self.renderer = mujoco.Renderer(model, height, width)
            except Exception as e:  # noqa: BLE001  (each GL backend fails with its own error type)
                error = (f"--video: no offscreen OpenGL with MUJOCO_GL={gl} ({type(e).__name__}); on a CPU machine "
                         "install OSMesa (apt-get install libosmesa6), on a GPU machine use MUJOCO_GL=egl")
            gc.collect()
        finally:
            sys.unraisablehook = hook
        if error:
            raise VideoError(error)
        try:
            import imageio.v2 as imageio
        except ImportError:
            self.renderer.close()
            raise VideoError("--video: writing MP4 needs imageio and imageio-ffmpeg: pip install -e '.[video]'")
        self._imageio = imageio
        self.model, self.data, self.fps = model, mujoco.MjData(model), float(fps)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.cam.trackbodyid = model.body(body).id
        for k, v in CAMERA.items():
            setattr(self.cam, k, v)
        self.frames = []

    def add(self, qpos):
        import mujoco

        self.data.qpos[:] = np.asarray(qpos, dtype=np.float64)
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.cam)
        self.frames.append(self.renderer.render().copy())

    def save(self, path):
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self._imageio.mimwrite(path, self.frames, fps=self.fps, codec="libx264", quality=7, macro_block_size=1)
        return path

    def close(self):
        self.renderer.close()
