"""`mjchain render`: a real logged mujoco run, replayed and rendered by MuJoCo's own renderer
(EGL), encoded and read back."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys

import imageio.v2 as imageio
import imageio.v3 as iio
import mujoco
import numpy as np
import pytest
from conftest import variant
from PIL import Image

import mjchain
from mjchain.cli import main
from mjchain.render import (
    MSG_EMPTY,
    MSG_FORMAT,
    MSG_NO_MUJOCO,
    MSG_SIZE,
    ReplayRenderer,
    gif_delay,
    load_replay,
)
from mjchain.robot import CHASSIS_BODY

DURATION = 3.0  # s of logged run


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """A real 3 s mujoco run of the paper's Fig. 2 scenario, written to its run folder."""
    out = tmp_path_factory.mktemp("render") / "fig2"
    mjchain.run(variant("fig2-circle-kexp", duration=DURATION), modes=["mujoco"], log_dir=out)
    return out


@pytest.fixture(scope="module")
def replayer(logged):
    with ReplayRenderer(load_replay(logged), 320, 240) as rr:
        yield rr


def _frames_differ(frames) -> list[float]:
    """Mean absolute difference of consecutive frames, grey levels."""
    f = np.asarray(frames, dtype=float)
    return np.abs(np.diff(f, axis=0)).mean(axis=(1, 2, 3)).tolist()


@pytest.mark.slow
def test_mp4_of_two_seconds(logged, capsys):
    # no -o: mujoco.mp4 beside the log
    assert main(["render", str(logged), "--to", "2", "--fps", "10", "--size", "320x240"]) == 0
    out = logged / "mujoco.mp4"
    assert f"wrote {out}: 20 frames of 320x240, t = 0.00–1.90 s" in capsys.readouterr().out
    frames = imageio.mimread(out, memtest=False)
    assert len(frames) == 20  # 2 s at 10 frames/s
    with imageio.get_reader(out) as reader:
        assert reader.get_meta_data()["fps"] == 10.0
    assert all(f.shape == (240, 320, 3) and f.dtype == np.uint8 for f in frames)
    # the camera, the robot, its trace and the overlay's clock move every frame
    assert min(_frames_differ(frames)) > 0.25


@pytest.mark.slow
def test_gif_with_window_and_speed(logged, tmp_path):
    out = tmp_path / "a.gif"
    args = ["render", str(logged / "run.mcap"), "-o", str(out), "--from", "0.5", "--to", "2.5"]
    assert main([*args, "--fps", "10", "--speed", "2", "--size", "160x120"]) == 0
    frames = iio.imread(out, index=None)
    assert frames.shape == (10, 120, 160, 3)  # 2 s of log at 2x: 1 s of video at 10 frames/s
    assert min(_frames_differ(frames)) > 0.25
    with Image.open(out) as im:
        assert im.info["duration"] == 100 and im.info["loop"] == 0  # ms per frame, forever
    assert [gif_delay(fps) for fps in (10, 15, 30, 50, 100)] == [100, 70, 30, 20, 20]


def test_frames_show_the_ticks_of_their_times(replayer):
    # a frame at t s shows the logged tick nearest t: the overlay's clock says so
    assert [replayer.tick_at(t) for t in (0.0, 0.004, 0.006, 1.0, 2.999, 9.0)] == [
        0,
        0,
        1,
        100,
        300,
        300,
    ]


@pytest.mark.parametrize("k", [0, 120, 250, 300])
def test_the_replay_puts_the_robot_in_its_logged_state(replayer, k):
    """The robot's own read-outs of the posed state give back the logged pose and tilt."""
    r = replayer.replay
    replayer.pose(k)
    x, y, yaw = replayer.robot.pose()
    roll, pitch = replayer.robot.roll_pitch()
    assert (x, y) == pytest.approx((r.x[k], r.y[k]), abs=1e-12)
    assert math.remainder(yaw - r.theta[k], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert (roll, pitch) == pytest.approx((r.roll[k], r.pitch[k]), abs=1e-12)


def _pixel(renderer: mujoco.Renderer, point) -> tuple[int, int]:
    """(row, column) of a world point, from the camera the renderer drew with: the average of
    the scene's stereo pair, its frustum as mjr_render applies it (half width = aspect × top
    when frustum_width is 0)."""
    cam = mujoco.mjv_averageCamera(renderer.scene.camera[0], renderer.scene.camera[1])
    forward, up = np.array(cam.forward), np.array(cam.up)
    right = np.cross(forward, up)
    d = np.asarray(point, dtype=float) - np.array(cam.pos)
    depth = d @ forward
    assert depth > cam.frustum_near
    xn, yn = (d @ right) * cam.frustum_near / depth, (d @ up) * cam.frustum_near / depth
    w, h = renderer.width, renderer.height
    top, bottom = cam.frustum_top, cam.frustum_bottom
    half = 0.5 * cam.frustum_width if cam.frustum_width > 0 else (w / h) * top
    col = (xn - (cam.frustum_center - half)) / (2 * half) * w
    row = (top - yn) / (top - bottom) * h
    return int(row), int(col)


def test_the_robot_appears_where_its_logged_pose_says(replayer):
    r, model = replayer.replay, replayer.model
    chassis = model.body(CHASSIS_BODY).id
    z = replayer.robot.geometry.wheel_radius  # the axle's height (the base site) at rest
    seen = []
    for k in (0, 100, 200, 300):
        seg = replayer.segmentation(k)
        assert seg.shape == (240, 320, 2)
        base = (r.x[k], r.y[k], z)
        row, col = _pixel(replayer.renderer, base)
        assert 0 <= row < 240 and 0 <= col < 320, (k, row, col)
        oid, otype = seg[row, col]
        assert otype == mujoco.mjtObj.mjOBJ_GEOM, (k, row, col, seg[row, col])
        assert model.body_rootid[model.geom_bodyid[oid]] == chassis, model.geom(oid).name
        # a floor point 1 m from the robot, towards the camera: not the robot
        cam = np.array(mujoco.mjv_averageCamera(*replayer.renderer.scene.camera).pos)
        toward = (cam - base)[:2] / np.linalg.norm((cam - base)[:2])
        row2, col2 = _pixel(replayer.renderer, (r.x[k] + toward[0], r.y[k] + toward[1], 0.0))
        assert 0 <= row2 < 240 and 0 <= col2 < 320
        oid2, otype2 = seg[row2, col2]
        assert otype2 != mujoco.mjtObj.mjOBJ_GEOM or model.geom_bodyid[oid2] == 0
        seen.append((row, col))
    # the camera follows with a lag: the robot moves about the picture, not pinned at its centre
    assert len(set(seen)) == len(seen)


def test_the_rendered_frame_is_the_segmented_scene(replayer):
    # the robot's pixels in the picture are red (its chassis) where the segmentation says
    k = 150
    seg = replayer.segmentation(k)
    image = replayer.frame(k)
    model = replayer.model
    chassis_body = model.geom("chassis_body").id
    mask = (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM) & (seg[..., 0] == chassis_body)
    assert mask.sum() > 100
    red = image[mask].astype(float)
    assert (red[:, 0] > red[:, 1] + 40).mean() > 0.9  # model rgba 0.8 0.1 0.1
    floor = (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM) & (seg[..., 0] == model.geom("floor").id)
    assert (image[floor].astype(float)[:, 2] > image[floor].astype(float)[:, 0]).mean() > 0.9


def _error(capsys) -> str:
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    return err[0]


def test_errors_exit_2_in_one_line(logged, tmp_path, capsys):
    run = str(logged)
    r = load_replay(logged)
    assert main(["render", run, "--from", "5"]) == 2
    assert _error(capsys) == "mjchain: error: " + MSG_EMPTY.format(
        t0=0.0, t1=r.t[-1], start=5.0, end=r.t[-1]
    )
    assert main(["render", run, "--from", "2", "--to", "1"]) == 2
    assert _error(capsys) == "mjchain: error: " + MSG_EMPTY.format(
        t0=0.0, t1=r.t[-1], start=2.0, end=1.0
    )
    assert main(["render", run, "--size", "640x481"]) == 2
    assert _error(capsys) == "mjchain: error: " + MSG_SIZE.format(max=4096, got="640x481")
    assert main(["render", run, "--size", "big"]) == 2
    assert _error(capsys) == "mjchain: error: " + MSG_SIZE.format(max=4096, got="big")
    out = tmp_path / "a.avi"
    assert main(["render", run, "-o", str(out)]) == 2
    assert _error(capsys) == "mjchain: error: " + MSG_FORMAT.format(
        path=out, formats=".mp4 or .gif", suffix=".avi"
    )
    assert main(["render", run, "--fps", "0"]) == 2
    assert _error(capsys) == "mjchain: error: --fps: expected a number > 0, got 0"
    assert main(["render", run, "--speed", "-1"]) == 2
    assert _error(capsys) == "mjchain: error: --speed: expected a number > 0, got -1"
    assert main(["render", str(tmp_path / "missing")]) == 2
    assert "no such file" in _error(capsys)
    assert not list(tmp_path.iterdir())


def test_a_run_without_mujoco_mode(tmp_path, capsys):
    out = tmp_path / "sampled"
    mjchain.run(variant("fig2-circle-kexp", duration=1.0), modes=["sampled"], log_dir=out)
    assert main(["render", str(out)]) == 2
    assert _error(capsys) == "mjchain: error: " + MSG_NO_MUJOCO.format(path=out, modes="sampled")
    assert not (out / "mujoco.mp4").exists()


@pytest.mark.slow
def test_no_gl_backend_exits_2_in_one_line(logged, tmp_path):
    # glfw needs a display: without one there is no OpenGL context
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"
    out = tmp_path / "a.mp4"
    p = subprocess.run(
        [sys.executable, "-m", "mjchain", "render", str(logged), "-o", str(out), "--to", "1"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2, p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith(
        "mjchain: error: no OpenGL context for offscreen rendering (MUJOCO_GL=glfw): "
    )
    assert "MUJOCO_GL=egl (system packages libegl1 libgl1-mesa-dri)" in lines[0]
    assert not list(tmp_path.iterdir())  # nothing written, no temporary file left


def test_a_non_finite_pose_ends_the_replay(logged, monkeypatch):
    import mjchain.render as render

    run = mjchain.load_run(logged)
    series = dict(run["mujoco"])
    series["y"] = series["y"].copy()
    series["y"][150:] = np.nan  # a state gone non-finite at tick 150
    mode = dataclasses.replace(run.results["mujoco"], series=mjchain.TimeSeries(series))
    cut = dataclasses.replace(run, results={"mujoco": mode})
    monkeypatch.setattr(render, "load_run", lambda path: cut)
    replay = load_replay(logged)
    assert replay.n == 150 and np.isfinite(replay.y).all()
    assert replay.t[-1] == run["mujoco"].t[149]
    series["y"][:] = np.nan
    with pytest.raises(render.RenderError, match="expected a finite logged pose"):
        load_replay(logged)
