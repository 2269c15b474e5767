"""The Meshcat replay: scene content, HTML export, the loopback server, the CLI hooks."""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import math
import re
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("meshcat")

import umsgpack

from pa_osc.cli import main as cli_main
from pa_osc.cli.viz_args import add_viz_arguments, run_viz_from_args
from pa_osc.config.robot import Robot
from pa_osc.errors import ConfigError, RolloutError
from pa_osc.simulation import Plant, RolloutBuffer
from pa_osc.simulation.rollout import Rollout
from pa_osc.viz import (
    build_replay_scene,
    replay_html,
    serve_replay,
    show_replay,
    write_replay_html,
)
from pa_osc.viz.scene_commands import ROOT
from pa_osc.viz.urdf_visuals import parse_visuals


def make_rollout(
    n: int = 3, duration: float = 1.0, dt: float = 0.01, moving: bool = False
) -> Rollout:
    """An open-loop run of the true plant under small sinusoidal torques."""
    robot = Robot.uniform(n, convention="y_ccw")
    plant = Plant(robot)
    steps = round(duration / dt) + 1
    buffer = RolloutBuffer(steps, n)
    q, dq = np.linspace(0.4, 1.0, n), np.zeros(n)
    for k in range(steps):
        t = k * dt
        u = 0.8 * np.sin(np.arange(1, n) * 2.0 * t + 0.5)
        x = robot.ee_position(q)
        x_des = np.array([1.0, 0.5 + (0.2 * math.sin(math.pi * t) if moving else 0.0)])
        buffer.append(
            t=t,
            q=q,
            dq=dq,
            u=u,
            tau_osc=np.r_[0.0, u],
            x=x,
            x_des=x_des,
            err=float(np.linalg.norm(x_des - x)),
            p1=0.0,
            sigma_min=1.0,
            qp_iters=1,
            qp_status=0,
            saturated=np.zeros(n - 1, dtype=bool),
            step_time=1e-4,
        )
        q, dq = plant.step(q, dq, u, dt)
    meta = {"robot_urdf": robot.urdf, "ee_frame": robot.ee_frame, "scenario": "open_loop"}
    return buffer.freeze(meta=meta)


@pytest.fixture(scope="module")
def rollout() -> Rollout:
    return make_rollout()


@pytest.fixture(scope="module")
def tracking() -> Rollout:
    return make_rollout(n=4, moving=True)


def animation_of(commands: tuple[dict, ...]) -> dict:
    found = [c for c in commands if c["type"] == "set_animation"]
    assert len(found) == 1
    return found[0]


def clip_for(commands: tuple[dict, ...], path: str) -> dict:
    clips = {a["path"]: a["clip"] for a in animation_of(commands)["animations"]}
    return clips[f"{ROOT}/{path}"]


# ------------------------------------------------------------------------- import


def test_importing_pa_osc_viz_does_not_import_meshcat() -> None:
    code = "import sys, pa_osc.viz; print('meshcat' in sys.modules, 'tornado' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == ["False", "False"]


def test_every_name_in_viz_all_exists() -> None:
    import pa_osc.viz

    assert pa_osc.viz.__all__
    for name in pa_osc.viz.__all__:
        assert getattr(pa_osc.viz, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = pa_osc.viz.nope  # type: ignore[attr-defined]


# ------------------------------------------------------------------------- scene


def test_visuals_come_from_the_urdf_with_their_colours() -> None:
    robot = Robot.uniform(4)
    visuals = parse_visuals(robot.urdf)
    boxes = [v for v in visuals if v.kind == "box"]
    cylinders = {v.link: v for v in visuals if v.kind == "cylinder"}
    spheres = [v for v in visuals if v.kind == "sphere"]
    assert [v.link for v in boxes] == ["link1", "link2", "link3", "link4"]
    assert all(v.rgba == pytest.approx((0.15, 0.35, 0.85, 1.0)) for v in boxes)
    assert cylinders["link1"].rgba == pytest.approx((0.90, 0.15, 0.10, 1.0))  # passive: red
    assert cylinders["link2"].rgba == pytest.approx((0.25, 0.25, 0.25, 1.0))  # motor: grey
    assert [v.link for v in spheres] == ["ee"]
    assert boxes[0].origin[0, 3] == pytest.approx(0.5)  # box centred on the 1 m link


def test_scene_draws_arm_passive_ring_target_and_trace(rollout: Rollout) -> None:
    scene = build_replay_scene(rollout, fps=30.0)
    paths = scene.paths()
    for link in ("link1", "link2", "link3", "ee"):
        assert any(p.startswith(f"{ROOT}/robot/{link}/visual_") for p in paths), link
    assert f"{ROOT}/robot/link1/passive_ring" in paths
    assert f"{ROOT}/target" in paths
    assert f"{ROOT}/target_path" not in paths  # a set-point has no path to draw
    assert sum(p.startswith(f"{ROOT}/trace/chunk_") for p in paths) >= 10
    assert scene.frames == math.ceil(1.0 * 30.0) + 1
    assert scene.duration == pytest.approx(1.0)
    assert "open_loop" in scene.title


def test_keyframes_follow_the_forward_kinematics(rollout: Rollout) -> None:
    scene = build_replay_scene(rollout, fps=20.0)
    clip = clip_for(scene.commands, "robot/ee")
    assert clip["fps"] == 20.0
    position = {t["name"]: t for t in clip["tracks"]}[".position"]["keys"]
    assert len(position) == scene.frames
    robot = Robot.from_urdf(rollout.meta["robot_urdf"])
    for key, q in ((position[0], rollout.q[0]), (position[-1], rollout.q[-1])):
        assert key["value"][:2] == pytest.approx(robot.ee_position(q), abs=1e-9)


def test_speed_shortens_playback_not_the_path(rollout: Rollout) -> None:
    normal = build_replay_scene(rollout, fps=30.0, speed=1.0)
    fast = build_replay_scene(rollout, fps=30.0, speed=4.0)
    assert fast.duration == pytest.approx(normal.duration / 4)
    last = clip_for(fast.commands, "robot/ee")["tracks"][0]["keys"][-1]
    assert last["time"] / 30.0 == pytest.approx(fast.duration)
    assert last["value"] == pytest.approx(
        clip_for(normal.commands, "robot/ee")["tracks"][0]["keys"][-1]["value"]
    )


def test_tracking_run_shows_the_desired_path_and_a_moving_target(tracking: Rollout) -> None:
    scene = build_replay_scene(tracking)
    assert f"{ROOT}/target_path" in scene.paths()
    keys = clip_for(scene.commands, "target")["tracks"][0]["keys"]
    ys = [k["value"][1] for k in keys]
    assert max(ys) - min(ys) == pytest.approx(np.ptp(tracking.x_des[:, 1]), abs=0.01)
    later = clip_for(scene.commands, "trace/chunk_05")["tracks"][0]
    assert later["name"] == ".visible"
    assert [k["value"] for k in later["keys"]] == [False, True]  # the trace grows


def test_camera_looks_down_from_high_enough(rollout: Rollout) -> None:
    scene = build_replay_scene(rollout)
    camera = [c for c in scene.commands if c["path"] == "/Cameras/default/rotated/<object>"]
    assert len(camera) == 1
    x, height, offset = camera[0]["value"]
    assert x == 0.0 and 0 < offset < 0.05 * height
    reach = float(np.max(np.abs(rollout.x)))
    assert height * math.tan(math.radians(37.5)) > reach


def test_messages_are_msgpack_of_the_commands(rollout: Rollout) -> None:
    scene = build_replay_scene(rollout)
    messages = scene.messages()
    assert len(messages) == len(scene.commands)
    decoded = umsgpack.unpackb(messages[-1])
    assert decoded["type"] == "set_animation"
    assert decoded["options"]["play"] is True


def test_a_urdf_without_visuals_still_draws_bars(rollout: Rollout) -> None:
    urdf = re.sub(r"<visual>.*?</visual>", "", rollout.meta["robot_urdf"], flags=re.S)
    bare = Rollout(
        **{name: getattr(rollout, name) for name in ("t", "q", "dq", "u", "tau_osc", "x")},
        **{
            name: getattr(rollout, name)
            for name in ("x_des", "err", "p1", "sigma_min", "qp_iters", "qp_status")
        },
        saturated=rollout.saturated,
        step_time=rollout.step_time,
        meta={**rollout.meta, "robot_urdf": urdf},
    )
    paths = build_replay_scene(bare).paths()
    assert [p for p in paths if p.endswith("/bar")] == [
        f"{ROOT}/robot/link{i}/bar" for i in (1, 2, 3)
    ]


def test_errors_name_the_cause(rollout: Rollout) -> None:
    no_urdf = Rollout(
        **{name: getattr(rollout, name) for name in rollout.__dataclass_fields__ if name != "meta"}
        | {"meta": {}}
    )
    with pytest.raises(RolloutError, match="robot_urdf"):
        build_replay_scene(no_urdf)
    with pytest.raises(ConfigError, match="fps must be a positive number"):
        build_replay_scene(rollout, fps=0.0)
    with pytest.raises(ConfigError, match="speed"):
        build_replay_scene(rollout, speed=float("nan"))
    with pytest.raises(RolloutError, match="3 joints but its robot has 4"):
        build_replay_scene(rollout, robot=Robot.uniform(4))


# -------------------------------------------------------------------------- HTML


def test_html_is_self_contained(rollout: Rollout, tmp_path: Path) -> None:
    path = write_replay_html(rollout, tmp_path / "sub" / "replay.html", fps=10.0)
    text = path.read_text(encoding="utf-8")
    assert path == tmp_path / "sub" / "replay.html"
    assert "MeshCat.Viewer" in text and "handle_command_bytearray" in text
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)\s*=\s*["'](https?:|//)""", text)
    assert "viewer.connect" not in text
    assert len(text) > 500_000  # the viewer bundle is inlined
    assert not list(tmp_path.glob("sub/.*.tmp"))  # written atomically, no leftovers
    block = re.search(r'<script id="pa-osc-commands" type="application/json">(.*?)</script>', text)
    assert block is not None
    embedded = [base64.b64decode(m) for m in json.loads(block.group(1))]
    assert [umsgpack.unpackb(m)["type"] for m in embedded] == [
        c["type"] for c in build_replay_scene(rollout, fps=10.0).commands
    ]
    assert replay_html(rollout, fps=10.0).count("MeshCat.Viewer(") == 1


def test_inline_notebook_replay(rollout: Rollout) -> None:
    shown = show_replay(rollout, height=300)
    assert shown.data.startswith('<div style="height: 300px')
    assert "<iframe srcdoc=" in shown.data and "&lt;script&gt;" in shown.data


# ------------------------------------------------------------------------ server


def test_server_binds_loopback_and_serves_viewer_and_scene(rollout: Rollout) -> None:
    scene = build_replay_scene(rollout)
    with serve_replay(scene) as server:
        assert server.host == "127.0.0.1"
        assert server.url == f"http://127.0.0.1:{server.port}/static/"
        page = urllib.request.urlopen(server.url, timeout=10).read().decode()
        assert "viewer.connect()" in page and 'src="main.min.js"' in page
        bundle = urllib.request.urlopen(server.url + "main.min.js", timeout=10).read()
        assert b"MeshCat" in bundle
        received = asyncio.run(_receive(f"ws://127.0.0.1:{server.port}/", len(scene.messages())))
        assert received == scene.messages()
        assert server.served_clients == 1
    assert not server.running
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", server.port), timeout=2).close()


async def _receive(url: str, count: int) -> list[bytes]:
    from tornado.websocket import websocket_connect

    connection = await asyncio.wait_for(websocket_connect(url), 10)
    messages = []
    for _ in range(count):
        message = await asyncio.wait_for(connection.read_message(), 10)
        assert isinstance(message, bytes)
        messages.append(message)
    connection.close()
    return messages


def test_server_refuses_a_busy_port(rollout: Rollout) -> None:
    with serve_replay(rollout) as server, pytest.raises(ConfigError, match="choose another"):
        serve_replay(rollout, port=server.port)


def test_show_replaces_the_scene_for_new_clients(rollout: Rollout, tracking: Rollout) -> None:
    with serve_replay(rollout) as server:
        server.show(tracking)
        new = build_replay_scene(tracking)
        received = asyncio.run(_receive(f"ws://127.0.0.1:{server.port}/", len(new.commands)))
        assert umsgpack.unpackb(received[-1])["type"] == "set_animation"
        assert len(received) == len(new.commands)


# --------------------------------------------------------------------------- CLI


def test_viz_arguments_default_to_loopback_and_nothing() -> None:
    parser = add_viz_arguments(argparse.ArgumentParser())
    args = parser.parse_args([])
    assert (args.viz, args.html, args.host, args.port, args.speed) == (
        False,
        None,
        "127.0.0.1",
        None,
        1.0,
    )
    with pytest.raises(SystemExit):
        parser.parse_args(["--speed", "0"])


def test_run_viz_from_args_does_nothing_without_flags(
    rollout: Rollout, capsys: pytest.CaptureFixture[str]
) -> None:
    args = add_viz_arguments(argparse.ArgumentParser()).parse_args([])
    assert run_viz_from_args(rollout, args) == 0
    assert capsys.readouterr().out == ""


def test_cli_view_writes_html_and_serves_for_a_while(
    rollout: Rollout, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = rollout.save(tmp_path / "run.npz")
    html = tmp_path / "replay.html"
    assert cli_main(["view", str(run), "--html", str(html), "--speed", "2"]) == 0
    assert html.is_file() and "MeshCat.Viewer" in html.read_text()
    out = capsys.readouterr().out
    assert "N = 3" in out and f"wrote {html}" in out and "Meshcat replay at" not in out
    assert cli_main(["view", str(run), "--viz-seconds", "0.2"]) == 0
    assert re.search(r"Meshcat replay at http://127\.0\.0\.1:\d+/static/", capsys.readouterr().out)


def test_cli_view_reports_a_missing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli_main(["view", str(tmp_path / "nope.npz"), "--html", str(tmp_path / "x.html")]) == 2
    assert "no such rollout file" in capsys.readouterr().err


def test_every_replay_carries_its_readout_scale_bar_and_no_world_axes(
    rollout: Rollout,
) -> None:
    from pa_osc.viz.scene_commands import READOUT_PROPERTY, TIP_ORDER, scale_length

    scene = build_replay_scene(rollout, fps=10.0)
    (readout,) = [c for c in scene.commands if c.get("property") == READOUT_PROPERTY]
    value = readout["value"]
    assert len(value["lines"]) == scene.frames and value["fps"] == 10.0
    q1 = float(np.interp(rollout.t[-1], rollout.t, rollout.q[:, 0]))
    assert value["lines"][-1].startswith(f"passive q1 = {q1:+.3f} rad, p1 = ")
    hidden = [c for c in scene.commands if c.get("path") == "/Axes"]
    assert hidden and hidden[0]["value"] is False
    objects = {c["path"]: c for c in scene.commands if c["type"] == "set_object"}
    tip, target = objects[f"{ROOT}/tip_marker"], objects[f"{ROOT}/target"]
    assert tip["object"]["object"]["renderOrder"] == TIP_ORDER
    assert target["object"]["object"]["renderOrder"] < TIP_ORDER  # the tip above the target
    assert f"{ROOT}/scale_bar/length" in objects
    assert [scale_length(x) for x in (4.0, 3.9, 0.5, 9.0)] == [1.0, 0.5, 0.1, 2.0]


def test_a_tracking_replay_draws_the_desired_path_as_a_solid_band(tracking: Rollout) -> None:
    objects = {
        c["path"]: c for c in build_replay_scene(tracking).commands if c["type"] == "set_object"
    }
    band = objects[f"{ROOT}/target_path_band"]
    (geometry,) = band["object"]["geometries"]
    packed = geometry["data"]["attributes"]["position"]["array"]  # msgpack Ext of float32
    vertices = np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 3)
    left, right = vertices[0::2, :2], vertices[1::2, :2]
    width = np.linalg.norm(left - right, axis=1)
    assert width == pytest.approx(width[0], rel=1e-4) and width[0] > 0.02  # [m], not a line
    centre = (left + right) / 2
    assert np.abs(centre[:, 1]).max() == pytest.approx(np.abs(tracking.x_des[:, 1]).max(), abs=0.01)
