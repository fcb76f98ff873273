"""Watch a run: the ``mujoco`` mode of a logged run, replayed and rendered offscreen.

**Replayed from the log, not re-simulated.** What follows a peaking onset is chaotic: the same
scenario rerun under MuJoCo 4.1.0 instead of 4.0.1 ends metres away after its onset, so a
re-simulation can show a different run from the one that was logged. The log holds the true
pose (``x``, ``y``, ``theta``), ``roll``, ``pitch`` and the measured wheel speeds at every
control tick, so the replay needs no physics: at each frame the robot's free joint is set from
the logged pose (its height is the model's rest height), the wheel joints from the integrated
measured wheel speeds, then ``mj_forward``, and MuJoCo's own renderer (`mujoco.Renderer`)
draws it. Each frame shows one logged tick (the one nearest the frame's time).

The camera follows the robot with a lag of `CAMERA_LAG` s. The scene also holds the reference
path (light grey), the reference point (a grey ball) and the robot's trace so far (orange); the
text overlay gives the time, the position error ``|(x, y) − (xr, yr)|`` and the oscillator rate
``k3 z / W`` (red above the scenario's ``analysis.rate_threshold``).

Headless by default: ``MUJOCO_GL`` is ``egl`` unless set otherwise before mujoco is imported
(``osmesa`` also works headless; both need Mesa: ``libegl1 libgl1-mesa-dri`` or
``libosmesa6``). The frames are encoded by `mjchain.video` (MP4: imageio, H.264; GIF: pillow).
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # read by mujoco when it is first imported

import mujoco
import numpy as np

from .api import load_run
from .errors import MjchainError, check_path
from .modes.mujoco_mode import load_robot
from .robot import BASE_SITE, ROOT_JOINT, WHEEL_JOINTS
from .scenario import Scenario
from .video import encode_frames, gif_delay

__all__ = [
    "CAMERA_LAG",
    "FORMATS",
    "RenderError",
    "RenderReport",
    "Replay",
    "ReplayRenderer",
    "frame_count",
    "frame_times",
    "gif_delay",
    "load_replay",
    "parse_size",
    "render_run",
]

FORMATS = (".mp4", ".gif")
DEFAULT_NAME = "mujoco.mp4"  # beside the log, without -o
MAX_SIZE = 4096  # px, either side
MAX_FRAMES = 100_000  # a video's frames (55 min at 30 frames/s): refused beyond, before work
MAX_GIF_BYTES = 1 << 30  # a GIF's frames are held until it is written: 1 byte per pixel each
CAMERA_LAG = 0.4  # s: the camera's look-at point follows the robot's base with this lag
CAMERA_DISTANCE = 3.5  # m
CAMERA_ELEVATION = -40.0  # degrees
CAMERA_AZIMUTH = 90.0  # degrees
PATH_SEGMENTS = 400  # line segments of the reference path (the whole run)
TRACE_SEGMENTS = 900  # line segments of the robot's trace (the whole run, drawn up to now)
LINE_Z = 0.004  # m above the floor
PATH_RGBA = (0.85, 0.85, 0.85, 1.0)
TRACE_RGBA = (1.0, 0.55, 0.1, 1.0)

MSG_NO_GL = (
    "no OpenGL context for offscreen rendering (MUJOCO_GL={gl}): {reason}; headless machines "
    "need MUJOCO_GL=egl (system packages libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa "
    "(libosmesa6), set before mujoco is imported"
)
MSG_NO_MUJOCO = "{path}: expected a run with a mujoco mode, got modes: {modes}"
MSG_EMPTY = (
    "empty time window: expected --from < --to within the logged mujoco mode "
    "({t0:g}–{t1:g} s), got --from {start:g} s, --to {end:g} s"
)
MSG_SIZE = (
    "--size: expected WIDTHxHEIGHT in pixels, even numbers from 16 to {max}, e.g. 640x480, "
    "got {got!r}"
)
MSG_FORMAT = "{path}: expected an output file ending in {formats}, got {suffix!r}"
MSG_FRAMES = (
    "expected at most {most} frames, got {n} ({span:g} s of the log at --speed {speed:g} and "
    "--fps {fps:g}); raise --speed, lower --fps or narrow --from/--to"
)
MSG_GIF_BYTES = (
    "{path}: a GIF holds every frame until it is written: expected at most {most} MB of frames, "
    "got {n} frames of {width}x{height} = {mb:.0f} MB; write an MP4, or lower --size or the "
    "number of frames"
)
MSG_UNWRITABLE = "{path}: cannot be written: {reason}"
MSG_EXTRA = (
    "{path}: a {fmt} needs the `render` extra, not installed (missing: {missing}); "
    "pip install 'mjchain[render]'"
)
# the modules of the `render` extra each output format needs (pillow draws the overlay)
EXTRA_MODULES = {".mp4": ("imageio", "imageio_ffmpeg", "PIL"), ".gif": ("PIL",)}
NO_RATE = "n/a"  # the overlay's rate of a controller that records none


class RenderError(MjchainError):
    """A run cannot be rendered: no GL backend, no mujoco mode, an empty window, bad options."""


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` → ``(640, 480)`` (width, height in px; even, 16 to `MAX_SIZE`)."""
    w, sep, h = text.strip().lower().partition("x")
    try:
        size = (int(w), int(h)) if sep else None
    except ValueError:
        size = None
    if size is None or not all(16 <= v <= MAX_SIZE and v % 2 == 0 for v in size):
        raise RenderError(MSG_SIZE.format(max=MAX_SIZE, got=text))
    return size


@dataclass(frozen=True)
class Replay:
    """The logged ``mujoco`` mode, as much as a replay needs: arrays of one row per tick.

    Attributes:
        scenario: the logged scenario (its robot model and overrides are the ones rendered).
        t: s. x, y: the true position of the axle midpoint, m. theta: true heading, rad
            (continuous). roll, pitch: chassis tilt, rad. wheel_l, wheel_r: measured wheel
            joint speeds, rad/s. xr, yr: the reference position, m. rate: the oscillator rate
            ``k3 z / W``, rad/s.
        onset: the logged run's peaking onset, s (None: no peaking, or no summary).
    """

    scenario: Scenario
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    wheel_l: np.ndarray
    wheel_r: np.ndarray
    xr: np.ndarray
    yr: np.ndarray
    rate: np.ndarray
    onset: float | None = None

    @property
    def n(self) -> int:
        return len(self.t)


REPLAY_CHANNELS = ("t", "x", "y", "theta", "roll", "pitch", "wheel_l", "wheel_r", "xr", "yr")


def load_replay(path: Path | str) -> Replay:
    """The ``mujoco`` mode of a logged run (a run folder or its ``run.mcap``).

    The one place this module reads a log: through `mjchain.load_run`, by channel names. A
    run that diverged on a non-finite state ends at its last tick with a finite pose.
    """
    run = load_run(path)
    series = run.modes.get("mujoco")
    if series is None or series.n == 0:
        modes = ", ".join(m for m, s in run.modes.items() if s.n) or "none"
        raise RenderError(MSG_NO_MUJOCO.format(path=path, modes=modes))
    cols = {c: np.asarray(series[c], dtype=float) for c in (*REPLAY_CHANNELS, "rate")}
    # a run that diverged on a non-finite state is shown up to its last finite tick
    finite = np.logical_and.reduce([np.isfinite(cols[c]) for c in REPLAY_CHANNELS])
    n = len(finite) if finite.all() else int(np.argmin(finite))
    if n == 0:
        raise RenderError(f"{path}: expected a finite logged pose, got none at the first tick")
    cols = {c: v[:n] for c, v in cols.items()}
    summary = (run.summary or {}).get("modes", {}).get("mujoco", {})
    return Replay(run.scenario, **cols, onset=summary.get("peaking_onset"))


def _quats(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of intrinsic z-y-x Euler angles (yaw, pitch, roll), rad:
    the inverse of `mjchain.robot.DiffDriveRobot.pose` and ``roll_pitch``. (n, 4)."""
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )


def _lagged(t: np.ndarray, p: np.ndarray, lag: float) -> np.ndarray:
    """``p`` (n, k) through a first-order lag of ``lag`` s, from ``p[0]`` at ``t[0]``."""
    out = np.empty_like(p)
    out[0] = p[0]
    gains = 1.0 - np.exp(-np.diff(t) / lag)
    for i, g in enumerate(gains.tolist(), start=1):
        out[i] = out[i - 1] + g * (p[i] - out[i - 1])
    return out


def _gl_backend() -> str:
    """The GL backend mujoco loaded when it was imported (``MUJOCO_GL`` then), e.g. ``egl``."""
    module = getattr(getattr(mujoco, "GLContext", None), "__module__", "")
    name = module.removeprefix("mujoco.")
    return name if name in ("egl", "osmesa", "glfw", "cgl", "wgl") else "unknown"


def _open_renderer(model: mujoco.MjModel, width: int, height: int, max_geom: int):
    gl = _gl_backend()
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. glfw's on a machine without a display
            return mujoco.Renderer(model, height, width, max_geom=max_geom)
    except Exception as exc:  # the GL backend's own error type: ImportError, FatalError, …
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise RenderError(MSG_NO_GL.format(gl=gl, reason=reason)) from None


class ReplayRenderer:
    """Poses the logged robot at a tick and renders it (`frame`); close it when done.

    Args:
        replay: the logged mode.
        width, height: px.
    """

    def __init__(self, replay: Replay, width: int = 640, height: int = 480) -> None:
        self.replay = replay
        self.width, self.height = width, height
        self.robot = robot = load_robot(replay.scenario)  # the run's model, overrides included
        model, data = robot.model, robot.data
        self.model, self.data = model, data
        # robot.reset(0, 0, 0) (done by the constructor) put the free joint at the rest height
        root = model.joint(ROOT_JOINT)
        self._a = int(root.qposadr[0])
        self._rest_z = float(data.qpos[self._a + 2])
        self._site = np.array(model.site(BASE_SITE).pos, dtype=float)
        self._wheels = [int(model.joint(j).qposadr[0]) for j in WHEEL_JOINTS]
        r = replay
        self._quat = _quats(r.theta, r.pitch, r.roll)
        dt = np.diff(r.t)
        self._phi = [  # wheel angles, rad: the measured speeds integrated (trapezoid)
            np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])
            for w in (r.wheel_l, r.wheel_r)
        ]
        base = np.stack([r.x, r.y, np.full(r.n, self._rest_z)], axis=1)
        self._lookat = _lagged(r.t, base, CAMERA_LAG) if r.n > 1 else base
        self._path = self._points(r.xr, r.yr, PATH_SEGMENTS)
        self._stride = max(1, math.ceil((r.n - 1) / TRACE_SEGMENTS))
        self._trace = np.stack([r.x, r.y, np.full(r.n, LINE_Z)], axis=1)
        self._err = np.hypot(r.x - r.xr, r.y - r.yr)
        self._rate_threshold = replay.scenario.spec.analysis.rate_threshold
        max_geom = model.ngeom + model.nsite + PATH_SEGMENTS + TRACE_SEGMENTS + 16
        self.renderer = _open_renderer(model, width, height, max_geom)
        scene = self.renderer.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # 3-4× faster with software GL
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.camera = cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.distance, cam.elevation, cam.azimuth = (
            CAMERA_DISTANCE,
            CAMERA_ELEVATION,
            CAMERA_AZIMUTH,
        )
        self._line_width = max(1.5, 2.0 * height / 480)
        self._font = None

    @staticmethod
    def _points(x: np.ndarray, y: np.ndarray, segments: int) -> np.ndarray:
        idx = np.unique(np.linspace(0, len(x) - 1, min(len(x), segments + 1)).round().astype(int))
        return np.stack([x[idx], y[idx], np.full(len(idx), LINE_Z)], axis=1)

    def tick_at(self, t: float) -> int:
        """The logged tick nearest the time ``t`` (s)."""
        k = np.searchsorted(self.replay.t, t - 0.5 * self.replay.scenario.dt)
        return int(min(k, self.replay.n - 1))

    def pose(self, k: int) -> None:
        """Put the robot in the logged state of tick ``k`` (``mj_forward``; no physics step)."""
        q, a = self.data.qpos, self._a
        quat = self._quat[k]
        offset = np.zeros(3)
        mujoco.mju_rotVecQuat(offset, self._site, quat)  # the base site, off the body origin
        q[a] = self.replay.x[k] - offset[0]
        q[a + 1] = self.replay.y[k] - offset[1]
        q[a + 2] = self._rest_z
        q[a + 3 : a + 7] = quat
        for adr, phi in zip(self._wheels, self._phi, strict=True):
            q[adr] = phi[k]
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def _scene(self, k: int) -> None:
        """Pose tick ``k``, aim the camera, fill the scene with the robot, paths and markers."""
        self.pose(k)
        self.camera.lookat[:] = self._lookat[k]
        self.renderer.update_scene(self.data, self.camera)
        scene = self.renderer.scene
        r = self.replay
        trace = self._trace[: k + 1 : self._stride]
        if (k % self._stride) != 0:
            trace = np.vstack([trace, self._trace[k]])
        self._lines(scene, self._path, PATH_RGBA)
        self._lines(scene, trace, TRACE_RGBA)
        if scene.ngeom < scene.maxgeom:  # the reference point
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([0.06, 0.0, 0.0]),
                np.array([r.xr[k], r.yr[k], 0.06]),
                np.eye(3).ravel(),
                np.array([0.9, 0.9, 0.9, 0.8], dtype=np.float32),
            )
            g.segid = scene.ngeom  # as mjv_updateScene numbers its geoms (segmentation)
            scene.ngeom += 1

    def _lines(self, scene, points: np.ndarray, rgba) -> None:
        rgba = np.array(rgba, dtype=np.float32)
        size, pos, mat = np.zeros(3), np.zeros(3), np.eye(3).ravel()
        n = min(len(points) - 1, scene.maxgeom - scene.ngeom)
        for i in range(n):
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, size, pos, mat, rgba)
            mujoco.mjv_connector(
                g, mujoco.mjtGeom.mjGEOM_LINE, self._line_width, points[i], points[i + 1]
            )
            g.segid = scene.ngeom
            scene.ngeom += 1

    def frame(self, k: int) -> np.ndarray:
        """The picture of tick ``k``: (height, width, 3) uint8 RGB, with the text overlay."""
        self._scene(k)
        image = self.renderer.render()
        return self._overlay(image, k)

    def segmentation(self, k: int) -> np.ndarray:
        """Tick ``k`` as (height, width, 2) int32: per pixel the object id and type (the
        `mujoco.mjtObj` of a model geom; −1 for the background)."""
        self._scene(k)
        self.renderer.enable_segmentation_rendering()
        try:
            return self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()

    def _overlay(self, image: np.ndarray, k: int) -> np.ndarray:
        from PIL import Image, ImageDraw, ImageFont

        r = self.replay
        if self._font is None:
            self._font = ImageFont.load_default(size=max(10, round(self.height / 26)))
        band = round(self.height / 15)
        image[:band] = (image[:band] * 0.35).astype(np.uint8)
        pil = Image.fromarray(image)
        draw = ImageDraw.Draw(pil)
        pad = max(3, band // 5)
        rate = float(r.rate[k])
        left = f"t {r.t[k]:6.2f} s    |e| {self._err[k]:.3f} m    "
        draw.text((pad, pad), left, font=self._font, fill=(255, 255, 255))
        x = pad + draw.textlength(left, font=self._font)
        hot = math.isfinite(rate) and abs(rate) > self._rate_threshold
        draw.text(
            (x, pad),
            rate_text(rate),
            font=self._font,
            fill=(255, 80, 60) if hot else (255, 255, 255),
        )
        if r.onset is not None and r.t[k] >= r.onset:
            note = f"peaking since {r.onset:.2f} s"
            draw.text(
                (self.width - pad - draw.textlength(note, font=self._font), pad),
                note,
                font=self._font,
                fill=(255, 80, 60),
            )
        return np.asarray(pil)

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> ReplayRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class RenderReport:
    """What `render_run` wrote: ``path``, ``frames``, ``width`` × ``height`` px, the logged
    time span shown ``start``–``end`` (s), and the rendering time (``wall``, s)."""

    path: Path
    frames: int
    width: int
    height: int
    start: float
    end: float
    wall: float

    @property
    def frames_per_second(self) -> float:
        """Frames rendered and encoded per second of wall time."""
        return self.frames / self.wall if self.wall > 0 else math.inf


def frame_count(t0: float, t1: float, start: float, end: float | None, fps: float, speed: float):
    """The number of frames of `frame_times` (computed, nothing built). Raises `RenderError` for
    an empty window or more than `MAX_FRAMES` frames."""
    stop = t1 if end is None else min(end, t1)
    n = math.ceil((stop - start) * fps / speed - 1e-9) if stop > start else 0
    if start < t0 or n <= 0:
        raise RenderError(
            MSG_EMPTY.format(t0=t0, t1=t1, start=start, end=end if end is not None else t1)
        )
    if n > MAX_FRAMES:
        raise RenderError(
            MSG_FRAMES.format(most=MAX_FRAMES, n=n, span=stop - start, speed=speed, fps=fps)
        )
    return n


def frame_times(t0: float, t1: float, start: float, end: float | None, fps: float, speed: float):
    """The logged times of the frames: from ``start`` s every ``speed / fps`` s, before ``end``
    (default and at most the last tick ``t1``). Raises `RenderError` for an empty window or more
    than `MAX_FRAMES` frames (`frame_count`)."""
    n = frame_count(t0, t1, start, end, fps, speed)
    return start + np.arange(n) * (speed / fps)


def _check_options(fps, speed, start, end, size) -> None:
    for name, value in (("fps", fps), ("speed", speed)):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise RenderError(f"--{name}: expected a number > 0, got {value!r}")
        if not (math.isfinite(value) and value > 0):
            raise RenderError(f"--{name}: expected a number > 0, got {value:g}")
    for name, value in (("--from", start), ("--to", end)):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise RenderError(f"{name}: expected a time in s, got {value!r}")
        if not math.isfinite(value):
            raise RenderError(f"{name}: expected a time in s, got {value:g}")
    ok = isinstance(size, tuple | list) and len(size) == 2
    ok = ok and all(isinstance(v, int) and not isinstance(v, bool) for v in size)
    if not ok or not all(16 <= v <= MAX_SIZE and v % 2 == 0 for v in size):
        raise RenderError(MSG_SIZE.format(max=MAX_SIZE, got=size))


def _output(run: Path, output: Path | str | None) -> Path:
    if output is None:
        return (run if run.is_dir() else run.parent) / DEFAULT_NAME
    out = check_path("output", output)
    if out.suffix.lower() not in FORMATS:
        raise RenderError(
            MSG_FORMAT.format(path=out, formats=" or ".join(FORMATS), suffix=out.suffix)
        )
    if not out.parent.is_dir():
        reason = "expected an existing folder, got none"
        if out.parent.exists():
            reason = f"expected a folder, got a file ({out.parent})"
        raise RenderError(MSG_UNWRITABLE.format(path=out, reason=reason))
    if out.is_dir():
        raise RenderError(MSG_UNWRITABLE.format(path=out, reason="expected a file, got a folder"))
    return out


def check_extra(out: Path) -> None:
    """Raise `RenderError` (`MSG_EXTRA`) if a module of the `render` extra that writing
    ``out`` needs cannot be imported."""
    import importlib

    missing = []
    for name in EXTRA_MODULES.get(out.suffix.lower(), ()):
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        fmt = out.suffix.lower().lstrip(".").upper()
        raise RenderError(MSG_EXTRA.format(path=out, fmt=fmt, missing=", ".join(missing)))


def rate_text(rate: float) -> str:
    """The overlay's rate: ``rate +0.123 rad/s``, or `NO_RATE` where the log holds none (a
    controller that records no oscillator rate logs NaN); ±inf (a diverged rate) as ``+inf``."""
    return f"rate {NO_RATE}" if math.isnan(rate) else f"rate {rate:+.3g} rad/s"


def _open_output(out: Path) -> Path:
    """Create the temporary file the video is encoded into (beside ``out``, renamed into place
    when complete): an output that cannot be written is refused before any frame is drawn."""
    tmp = out.with_name(f".{out.stem}.tmp-{os.getpid()}{out.suffix}")
    try:
        tmp.touch(exist_ok=False)
    except OSError as exc:
        raise RenderError(
            MSG_UNWRITABLE.format(path=out, reason=exc.strerror or type(exc).__name__)
        ) from None
    return tmp


def render_run(
    run: Path | str,
    output: Path | str | None = None,
    *,
    fps: float = 30.0,
    size: tuple[int, int] = (640, 480),
    start: float = 0.0,
    end: float | None = None,
    speed: float = 1.0,
) -> RenderReport:
    """Render the ``mujoco`` mode of a logged run to an MP4 or a GIF.

    Args:
        run: a run folder, or its ``run.mcap``.
        output: ``.mp4`` or ``.gif`` (default: ``mujoco.mp4`` beside the log).
        fps: frames per second of the video.
        size: (width, height), px.
        start, end: the logged time span to show, s (default: all of it).
        speed: logged seconds per second of video (2 = twice as fast).

    Raises:
        RenderError: bad options, no mujoco mode, an empty window, or no GL backend.
        LogError: the log cannot be read.
    """
    _check_options(fps, speed, start, end, size)
    run = check_path("run", run)
    out = _output(run, output)
    check_extra(out)  # before the log is read
    width, height = size
    replay = load_replay(run)
    n = frame_count(float(replay.t[0]), float(replay.t[-1]), start, end, fps, speed)
    if out.suffix.lower() == ".gif" and n * width * height > MAX_GIF_BYTES:
        mb = n * width * height / 1e6
        most = MAX_GIF_BYTES // 10**6
        raise RenderError(
            MSG_GIF_BYTES.format(path=out, most=most, n=n, width=width, height=height, mb=mb)
        )
    step = speed / fps
    tmp = _open_output(out)
    wall0 = time.perf_counter()
    try:
        with ReplayRenderer(replay, width, height) as rr:
            first, last = rr.tick_at(start), rr.tick_at(start + (n - 1) * step)
            encode_frames(tmp, lambda i: rr.frame(rr.tick_at(start + i * step)), n, fps)
        os.replace(tmp, out)
    except OSError as exc:  # e.g. the disk filled up while encoding
        raise RenderError(
            MSG_UNWRITABLE.format(path=out, reason=exc.strerror or type(exc).__name__)
        ) from None
    finally:
        tmp.unlink(missing_ok=True)
    wall = time.perf_counter() - wall0
    return RenderReport(out, n, width, height, float(replay.t[first]), float(replay.t[last]), wall)
