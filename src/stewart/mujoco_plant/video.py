"""A video of a run: the MuJoCo model posed along the run's q(t), rendered offscreen to MP4.

MuJoCo chooses its OpenGL backend from the environment variable ``MUJOCO_GL`` once, when
:mod:`mujoco` is imported, and a backend that cannot start may take the whole process down with
it. So the frames are rendered in a child process started with ``MUJOCO_GL`` set: the backend the
user named, or else ``egl`` (a GPU driver or Mesa's libEGL) and then ``osmesa`` (software). The
first child that renders wins. If none does, :func:`render_run` raises a :class:`RenderError`
naming ``MUJOCO_GL``, each backend tried and why it failed.

Each frame is the run's state at the sample nearest to ``k / fps``, put into the model by
:meth:`MujocoPlant.set_state <stewart.mujoco_plant.plant.MujocoPlant.set_state>` (the legs
assembled by inverse kinematics), so the video shows exactly the poses the run recorded. The MP4
is encoded by imageio-ffmpeg (the optional extra ``video``) and put at the path through
:func:`stewart.io.write_new_file`, which never replaces a file it may not.

Run as ``python -m stewart.mujoco_plant.video PAYLOAD``, this module is the child.
"""

from __future__ import annotations

import importlib.util
import math
import os
import pickle
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import StewartError, ValidationError
from ..platform import Platform

__all__ = ["OFFSCREEN_BACKENDS", "RenderError", "VideoResult", "frame_indices", "render_run"]

#: The offscreen backends tried, in order, when MUJOCO_GL is not set.
OFFSCREEN_BACKENDS = ("egl", "osmesa")
_AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
_ERROR_TAG = "stewart-video-error: "
_MAX_FPS = 240.0
_MAX_SIZE = (3840, 2160)


class RenderError(StewartError):
    """The video cannot be made here: no working offscreen OpenGL backend, or no video encoder."""


@dataclass(frozen=True)
class VideoResult:
    """What :func:`render_run` wrote."""

    path: Path
    frames: int
    fps: float
    width: int
    height: int
    backend: str  #: the MUJOCO_GL value that rendered it


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """For each video frame ``k`` (at ``t[0] + k / fps``, up to ``t[-1]``), the index of the
    sample nearest to it, shape (frames,).

    Parameters
    ----------
    t : ndarray, shape (rows,) [s]
        Increasing sample times.
    fps : float [1/s]
    """
    n = math.floor((t[-1] - t[0]) * fps * (1 + 1e-12)) + 1
    times = t[0] + np.arange(n) / fps
    right = np.clip(np.searchsorted(t, times), 1, len(t) - 1) if len(t) > 1 else np.zeros(n, dtype=np.int64)
    if len(t) == 1:
        return right
    left = right - 1
    return np.where(times - t[left] <= t[right] - times, left, right)


def _run_arrays(run) -> tuple[np.ndarray, np.ndarray]:
    """``(t, q)`` of a SimResult or of a table with columns t, q_X, ..., q_delta; the rows up to
    the first non-finite pose (a diverged run is drawn up to where it was still finite)."""
    allowed = ("a SimResult, or a table (mapping, pyarrow Table, DataFrame) with columns t, "
               + ", ".join(f"q_{a}" for a in _AXES))
    try:
        if hasattr(run, "q") and hasattr(run, "t") and not hasattr(run, "keys"):
            t, q = np.asarray(run.t, dtype=float), np.asarray(run.q, dtype=float)
        else:
            t = np.asarray(run["t"], dtype=float)
            q = np.column_stack([np.asarray(run[f"q_{a}"], dtype=float) for a in _AXES])
    except (KeyError, TypeError, IndexError, ValueError):
        raise ValidationError("run", type(run).__name__, allowed) from None
    if t.ndim != 1 or q.shape != (t.shape[0], 6):
        raise ValidationError("run", f"t {t.shape}, q {q.shape}", allowed + " (q of shape (rows, 6))")
    good = np.isfinite(t) & np.all(np.isfinite(q), axis=1)
    rows = int(np.argmin(good)) if not good.all() else len(t)
    if rows == 0:
        raise ValidationError("run", f"{len(t)} rows", "at least one row with a finite time and pose")
    t, q = t[:rows], q[:rows]
    if rows > 1 and not np.all(np.diff(t) > 0):
        raise ValidationError("run.t", "not increasing", "strictly increasing sample times")
    return t, q


def _check_options(path: Path, fps: float, width: int, height: int) -> None:
    if path.suffix.lower() != ".mp4":
        raise ValidationError("--video", str(path), "a file name ending in .mp4")
    if not (isinstance(fps, (int, float)) and not isinstance(fps, bool) and 0 < fps <= _MAX_FPS):
        raise ValidationError("fps", fps, f"frames per second, above 0 and at most {_MAX_FPS:g}")
    for name, value, top in (("width", width, _MAX_SIZE[0]), ("height", height, _MAX_SIZE[1])):
        if not (isinstance(value, int) and not isinstance(value, bool) and 16 <= value <= top and value % 2 == 0):
            raise ValidationError(name, value, f"an even number of pixels from 16 to {top} (H.264 needs even sizes)")


def _backends() -> list[str]:
    chosen = os.environ.get("MUJOCO_GL", "").strip()
    return [chosen] if chosen else list(OFFSCREEN_BACKENDS)


def _child_env(backend: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL=backend)
    # PyOpenGL must load the same platform library as MuJoCo's context
    if backend.lower() in OFFSCREEN_BACKENDS:
        env["PYOPENGL_PLATFORM"] = backend.lower()
    else:
        env.pop("PYOPENGL_PLATFORM", None)
    src = str(Path(__file__).resolve().parents[2])  # the child imports this same stewart
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _failure(proc: subprocess.CompletedProcess) -> str:
    lines = [ln.strip() for ln in (proc.stderr or "").splitlines() if ln.strip()]
    for ln in reversed(lines):
        if ln.startswith(_ERROR_TAG):
            return ln[len(_ERROR_TAG):]
    if proc.returncode < 0:
        return f"the renderer crashed (signal {-proc.returncode})" + (f": {lines[-1]}" if lines else "")
    return lines[-1] if lines else f"exit code {proc.returncode}"


def render_run(run, platform: Platform, path, fps: float = 30, *, width: int = 640, height: int = 480,
               force: bool = False, option: str = "--video", timeout: float = 1800.0) -> VideoResult:
    """Render a run on the MuJoCo model of ``platform`` to an MP4 file.

    Parameters
    ----------
    run : SimResult or table
        A :class:`~stewart.simulation.SimResult`, or a table with columns ``t`` [s] and
        ``q_X, q_Y, q_Z`` [m], ``q_beta, q_gamma, q_delta`` [rad] (``SimResult.table``, a run's
        Parquet file read by pyarrow, a CSV read by pandas). A run that diverged is drawn up to
        its last finite pose.
    platform : Platform
        The plant the run was made on.
    path : path-like
        The MP4 file to write (new, or replaced with ``force``; never a folder, symlink or device).
    fps : float [1/s]
        Frames per second of the video; each frame shows the sample nearest to its time.
    width, height : int [pixels]
        Frame size (even numbers).
    force : bool
        Replace an existing regular file at ``path``.
    option : str
        The option name used in messages about ``path``.
    timeout : float [s]
        Longest time one rendering attempt may take.

    Returns
    -------
    VideoResult

    Raises
    ------
    ValidationError
        Bad input (the run's columns, fps, the frame size, the path); nothing is written.
    RenderError
        imageio / imageio-ffmpeg are not installed, or no offscreen backend works: the message names
        MUJOCO_GL, each backend tried and its error. Nothing is written.
    """
    from ..io import check_new_file, write_new_file
    from .requirements import check_platform_for_mujoco

    path = Path(path)
    _check_options(path, fps, width, height)
    check_new_file(path, force, option)
    check_platform_for_mujoco(platform)
    t, q = _run_arrays(run)
    missing = [m for m in ("imageio", "imageio_ffmpeg") if importlib.util.find_spec(m) is None]
    if missing:
        raise RenderError(f"a video needs {' and '.join(missing)} (the optional extra: pip install 'stewart[video]'; "
                          "imageio-ffmpeg brings its own ffmpeg)")
    idx = frame_indices(t, float(fps))
    tried = []
    with tempfile.TemporaryDirectory(prefix="stewart-video-") as tmp:
        out = Path(tmp) / "video.mp4"
        payload = Path(tmp) / "payload.pickle"
        payload.write_bytes(pickle.dumps({"platform": platform, "q": q[idx], "t": t[idx], "fps": float(fps),
                                          "width": width, "height": height, "out": str(out),
                                          "parent": os.getpid()}))
        for backend in _backends():
            try:
                proc = subprocess.run([sys.executable, "-m", "stewart.mujoco_plant.video", str(payload)],
                                      env=_child_env(backend), capture_output=True, text=True, timeout=timeout,
                                      check=False)
            except subprocess.TimeoutExpired:
                tried.append(f"MUJOCO_GL={backend}: no frame after {timeout:g} s")
                continue
            if proc.returncode == 0 and out.is_file() and out.stat().st_size > 0:
                write_new_file(path, out.read_bytes(), force, option)
                return VideoResult(path, len(idx), float(fps), width, height, backend)
            tried.append(f"MUJOCO_GL={backend}: {_failure(proc).rstrip('.')}")
    user_set = bool(os.environ.get("MUJOCO_GL", "").strip())
    hint = ("unset MUJOCO_GL to let stewart try egl and osmesa, or set it to a backend that works here"
            if user_set else "install EGL (a GPU driver, or Mesa's libegl1) or OSMesa (libosmesa6), or set "
                             "MUJOCO_GL to a backend that works here")
    raise RenderError("MuJoCo's offscreen renderer does not work here, so no video was made; tried "
                      + "; ".join(tried) + f". {hint}")


# -- the child -------------------------------------------------------------------------------
def _camera(platform: Platform):
    """A fixed camera that frames the platform: looking at the legs' middle from above and aside."""
    import mujoco

    from .mjcf import visual_sizes
    span = max(visual_sizes(platform).base_radius, platform.home_height)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [0.0, 0.0, 0.45 * platform.home_height]
    cam.distance = 3.0 * span
    cam.azimuth, cam.elevation = 135.0, -20.0
    return cam


def _stamp(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` written in its top-left corner (Pillow comes with imageio)."""
    from PIL import Image, ImageDraw
    img = Image.fromarray(frame)
    ImageDraw.Draw(img).text((8, 6), text, fill=(235, 235, 235))
    return np.asarray(img)


def _render(job: dict) -> None:
    import imageio.v2 as imageio
    import mujoco

    from .plant import MujocoPlant
    platform, width, height = job["platform"], int(job["width"]), int(job["height"])
    plant = MujocoPlant(platform, control_period=1e-3)
    vis = plant.model.vis.global_
    vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)
    renderer = mujoco.Renderer(plant.model, height, width)
    cam = _camera(platform)
    zero = np.zeros(6)
    with imageio.get_writer(job["out"], fps=job["fps"], codec="libx264", macro_block_size=1,
                            ffmpeg_log_level="error") as writer:
        for ti, qi in zip(job["t"], job["q"]):
            plant.set_state(qi, zero, tol=math.inf)  # drawing, not simulating: any recorded pose is shown
            renderer.update_scene(plant.data, camera=cam)
            writer.append_data(_stamp(renderer.render(), f"t = {ti:.3f} s"))
    renderer.close()


def _child_main(argv: Sequence[str]) -> int:
    job = pickle.loads(Path(argv[0]).read_bytes())  # written by render_run in a private temp folder
    from .._internal.processes import die_with_parent
    die_with_parent(job["parent"])
    try:
        _render(job)
    except Exception as err:  # noqa: BLE001 (any failure of the GL stack or the encoder: one line for the parent)
        text = " ".join(f"{type(err).__name__}: {err}".split())
        print(_ERROR_TAG + text[:500], file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(_child_main(sys.argv[1:]))
