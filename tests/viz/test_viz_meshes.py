"""Model replays: any URDF with its meshes, a floating base, the end-effector trace.

UR5 and Panda from example-robot-data (Collada visuals) on a free-flying base under a
synthetic q(t) (the base drifting and turning, the joints moving); small URDFs with STL
and OBJ meshes written here for scale, origin and colour; the real-browser check.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("meshcat")
pytest.importorskip("trimesh")

import pinocchio as pin
import trimesh

from pa_osc.cli import main as cli_main
from pa_osc.errors import ConfigError, RolloutError
from pa_osc.simulation.rollout import Rollout
from pa_osc.viz import (
    build_model_replay_scene,
    build_replay_scene,
    replay_inputs,
    write_replay_html,
)
from pa_osc.viz.mesh_visuals import default_package_dirs, load_robot_visuals
from pa_osc.viz.scene_commands import ROOT
from tests.support.erd_robots import ROBOTS, drifting_q, erd_urdf


def animation_of(scene: Any) -> dict[str, dict[str, list[Any]]]:
    """path → track name → list of values, from the set_animation command."""
    (command,) = [c for c in scene.commands if c["type"] == "set_animation"]
    return {
        a["path"]: {tr["name"]: [k["value"] for k in tr["keys"]] for tr in a["clip"]["tracks"]}
        for a in command["animations"]
    }


def reference_placements(urdf: Path, root: str, q: np.ndarray) -> tuple[Any, list[list[Any]]]:
    """oMg of every visual at each row of q, by Pinocchio from the URDF file itself."""
    joint = {"free": pin.JointModelFreeFlyer(), "planar": pin.JointModelPlanar()}.get(root)
    model = (
        pin.buildModelFromUrdf(str(urdf))
        if joint is None
        else pin.buildModelFromUrdf(str(urdf), joint)
    )
    dirs = [str(d) for d in default_package_dirs()]
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=dirs)
    data, gdata = model.createData(), pin.GeometryData(geometry)
    rows = []
    for row in q:
        pin.forwardKinematics(model, data, row)
        pin.updateGeometryPlacements(model, data, geometry, gdata)
        rows.append([pin.SE3(gdata.oMg[i]) for i in range(geometry.ngeoms)])
    return geometry, rows


@pytest.fixture(scope="module", params=["ur5", "panda"])
def free_replay(request: pytest.FixtureRequest) -> tuple[str, Path, np.ndarray, np.ndarray, Any]:
    urdf = erd_urdf(request.param)
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    t = np.linspace(0.0, 2.0, 61)  # 30 fps over 2 s: the keyframes are the samples
    q = drifting_q(model, t, "free")
    scene = build_model_replay_scene(
        urdf, None, t, q, root_joint="free", ee_frame=ROBOTS[request.param][1]
    )
    return request.param, urdf, t, q, scene


def test_one_node_per_visual_each_with_mesh_data(free_replay: Any) -> None:
    _, urdf, _, q, scene = free_replay
    geometry, _ = reference_placements(urdf, "free", q[:1])
    objects = {c["path"]: c for c in scene.commands if c["type"] == "set_object"}
    for obj in geometry.geometryObjects:
        parts = [p for p in objects if p.startswith(f"{ROOT}/visuals/{obj.name}/part_")]
        assert parts, f"{obj.name} is not drawn"
        vertices = 0
        for path in parts:
            (geom,) = objects[path]["object"]["geometries"]
            assert geom["type"] == "BufferGeometry"
            position = geom["data"]["attributes"]["position"]
            assert position["itemSize"] == 3
            vertices += len(position["array"].data) // 12
        assert vertices > 300, f"{obj.name} has {vertices} vertices: not its mesh"
    drawn = {p.split("/")[4] for p in objects if p.startswith(f"{ROOT}/visuals/")}
    assert drawn == {obj.name for obj in geometry.geometryObjects}


def test_animated_poses_are_pinocchios_geometry_placements(free_replay: Any) -> None:
    _, urdf, t, q, scene = free_replay
    assert scene.frames == len(t)
    geometry, reference = reference_placements(urdf, "free", q)
    tracks = animation_of(scene)
    moved = 0.0
    for k in (0, 17, 30, 60):
        for i, obj in enumerate(geometry.geometryObjects):
            track = tracks[f"{ROOT}/visuals/{obj.name}"]
            x, y, z, w = track[".quaternion"][k]
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            np.testing.assert_allclose(
                track[".position"][k], reference[k][i].translation, atol=1e-9
            )
            np.testing.assert_allclose(rotation, reference[k][i].rotation, atol=1e-9)
            moved = max(
                moved,
                float(np.linalg.norm(reference[k][i].translation - reference[0][i].translation)),
            )
    assert moved > 0.2  # the base drifted: the check covers a moving base


@pytest.mark.parametrize("root", ["planar", "fixed"])
def test_planar_and_fixed_bases_animate_at_the_placements(root: str) -> None:
    urdf = erd_urdf("ur5")
    joint = pin.JointModelPlanar() if root == "planar" else None
    model = pin.buildModelFromUrdf(str(urdf), joint) if joint else pin.buildModelFromUrdf(str(urdf))
    assert model.nq == {"planar": 10, "fixed": 6}[root]
    t = np.linspace(0.0, 1.0, 31)
    q = drifting_q(model, t, root)
    scene = build_model_replay_scene(urdf.read_text(), None, t, q, root_joint=root)
    geometry, reference = reference_placements(urdf, root, q)
    tracks = animation_of(scene)
    for k in (0, 11, 30):
        for i, obj in enumerate(geometry.geometryObjects):
            np.testing.assert_allclose(
                tracks[f"{ROOT}/visuals/{obj.name}"][".position"][k],
                reference[k][i].translation,
                atol=1e-9,
            )


def test_keyframes_between_samples_interpolate_on_the_manifold() -> None:
    urdf = erd_urdf("ur5")
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    t = np.array([0.0, 1.0])
    q = drifting_q(model, np.array([0.0, 1.5]), "free")
    scene = build_model_replay_scene(urdf, None, t, q, root_joint="free", fps=4.0)
    quats = animation_of(scene)[f"{ROOT}/visuals/base_link_0"][".quaternion"]
    assert len(quats) == 5
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
    middle = pin.interpolate(model, q[0], q[1], 0.5)
    np.testing.assert_allclose(
        animation_of(scene)[f"{ROOT}/visuals/base_link_0"][".position"][2], middle[:3], atol=1e-12
    )


def test_the_trace_follows_the_end_effector(free_replay: Any) -> None:
    name, urdf, _, q, scene = free_replay
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    frame = model.getFrameId(ROBOTS[name][1])
    pin.framesForwardKinematics(model, data, q[-1])
    chunks = [c for c in scene.commands if c["path"].startswith(f"{ROOT}/trace/")]
    assert len(chunks) > 5
    last = chunks[-1]["object"]["geometries"][0]["data"]["attributes"]["position"]
    points = np.frombuffer(last["array"].data, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_allclose(points[-1], data.oMf[frame].translation, atol=1e-6)


def test_the_html_embeds_everything_and_stays_small(free_replay: Any, tmp_path: Path) -> None:
    name, _, _, _, scene = free_replay
    page = write_replay_html(scene, tmp_path / f"{name}.html")
    text = page.read_text(encoding="utf-8")
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)\s*=\s*["'](https?:|//)""", text)
    assert "package://" not in text and ".dae" not in text  # the mesh data, not its name
    assert "end-effector trace" in text
    assert page.stat().st_size < 6 * 2**20


# ------------------------------------------------------------ small URDFs, own meshes
def box_mesh(path: Path) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    mesh.export(str(path))
    return mesh


def one_link_urdf(filename: str, extra: str = "") -> str:
    return f"""<robot name="probe">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-3" upper="3"/></joint>
  <link name="arm"><visual>
    <origin xyz="0.5 0.1 -0.2" rpy="0.3 -0.4 1.1"/>
    <geometry><mesh filename="{filename}" scale="0.5 2 0.1"/></geometry>{extra}
  </visual></link>
</robot>"""


@pytest.mark.parametrize("suffix", [".stl", ".obj"])
def test_mesh_scale_origin_and_urdf_colour_are_applied(suffix: str, tmp_path: Path) -> None:
    mesh = box_mesh(tmp_path / f"box{suffix}")
    colour = '<material name="teal"><color rgba="0.1 0.6 0.5 1"/></material>'
    urdf = one_link_urdf(f"package://probe/box{suffix}", colour)
    (tmp_path / "probe").mkdir()
    (tmp_path / f"box{suffix}").rename(tmp_path / "probe" / f"box{suffix}")
    visuals = load_robot_visuals(urdf, [tmp_path], "free")
    (visual,) = visuals.visuals
    (part,) = visual.parts
    assert part.rgba == pytest.approx((0.1, 0.6, 0.5, 1.0))
    expected = np.unique(np.asarray(mesh.vertices) * [0.5, 2.0, 0.1], axis=0)
    np.testing.assert_allclose(np.unique(part.vertices, axis=0), expected, atol=1e-6)
    t = np.array([0.0, 1.0])
    q = np.array([[0.3, 0.2, 0.1, 0, 0, 0, 1, 0.7], [0.3, 0.2, 0.1, 0, 0, 0, 1, 0.9]])
    scene = build_model_replay_scene(urdf, [tmp_path], t, q, root_joint="free")
    (start,) = [
        c["matrix"]
        for c in scene.commands
        if c["type"] == "set_transform" and c["path"] == f"{ROOT}/visuals/arm_0"
    ]
    origin = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.4, 1.1), np.array([0.5, 0.1, -0.2]))
    arm = pin.SE3(pin.utils.rotate("z", 0.7), np.array([0.3, 0.2, 0.1]))
    np.testing.assert_allclose(
        np.asarray(start).reshape(4, 4).T, (arm * origin).homogeneous, atol=1e-6
    )


def test_a_dae_without_urdf_material_keeps_its_own_colours() -> None:
    visuals = load_robot_visuals(erd_urdf("panda"), None, None)
    colours = {part.rgba for v in visuals.visuals for part in v.parts}
    assert len(colours) >= 2  # the Panda's white shells and dark joints


def test_a_missing_mesh_names_the_file_and_the_folders_searched(tmp_path: Path) -> None:
    urdf = one_link_urdf("package://nowhere/meshes/arm.stl")
    with pytest.raises(ConfigError) as info:
        load_robot_visuals(urdf, [tmp_path], "free")
    message = str(info.value)
    assert "package://nowhere/meshes/arm.stl" in message
    assert str(tmp_path) in message and "package_dirs" in message


def test_q_that_does_not_fit_the_model_is_refused(tmp_path: Path) -> None:
    box_mesh(tmp_path / "box.stl")
    urdf = one_link_urdf(str(tmp_path / "box.stl"))
    with pytest.raises(ConfigError, match=r"q must be \(T, nq\) = \(2, 8\).*qx, qy, qz, qw"):
        build_model_replay_scene(urdf, [], [0.0, 1.0], np.zeros((2, 5)), root_joint="free")
    bad = np.zeros((2, 8))
    bad[:, 6] = 3.0  # a quaternion of norm 3
    with pytest.raises(ConfigError, match="row 0 is not a valid configuration"):
        build_model_replay_scene(urdf, [], [0.0, 1.0], bad, root_joint="free")
    with pytest.raises(ConfigError, match=r"'tip' is not a frame.*arm"):
        good = np.tile([0, 0, 0, 0, 0, 0, 1, 0.0], (2, 1))
        build_model_replay_scene(urdf, [], [0.0, 1.0], good, root_joint="free", ee_frame="tip")
    with pytest.raises(ConfigError, match=r"more than fits.*give fps"):
        build_model_replay_scene(urdf, [], [0.0, 3000.0], good, root_joint="free", fps=10.0)
    with pytest.raises(ConfigError, match="root_joint 'spherical'"):
        build_model_replay_scene(urdf, [], [0.0, 1.0], good, root_joint="spherical")


# --------------------------------------------------------------- rollouts and the CLI
def model_rollout(urdf: Path, t: np.ndarray, q: np.ndarray, nv: int, **meta: Any) -> Rollout:
    rows = len(t)
    zeros = np.zeros(rows)
    return Rollout(
        t=t, q=q, dq=np.zeros((rows, nv)), u=np.zeros((rows, nv - 6)),
        tau_osc=np.zeros((rows, nv)), x=np.zeros((rows, 3)), x_des=np.zeros((rows, 3)),
        err=zeros, p1=zeros, sigma_min=zeros + 1, qp_iters=zeros, qp_status=zeros,
        saturated=np.zeros((rows, nv - 6), dtype=bool), step_time=zeros,
        meta={"robot_urdf": urdf.read_text(), "scenario": "space_probe", **meta},
    )  # fmt: skip


def test_cli_view_writes_the_mesh_replay_of_a_rollout(tmp_path: Path) -> None:
    urdf = erd_urdf("ur5")
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    t = np.linspace(0.0, 1.0, 101)
    rollout = model_rollout(
        urdf, t, drifting_q(model, t, "free"), model.nv,
        root_joint="free", ee_frame="tool0", package_dirs=["/no/such/folder"],
    )  # fmt: skip
    inputs = replay_inputs(rollout)
    assert inputs.root_joint == "free" and inputs.ee_frame == "tool0"
    assert inputs.q.shape == (101, 13) and inputs.package_dirs == default_package_dirs()
    scene = build_replay_scene(rollout)  # dispatches on meta root_joint
    assert scene.title.startswith("space_probe: ur5 on a free-flying base")
    path = rollout.save(tmp_path / "space.npz")
    out = tmp_path / "space.html"
    assert cli_main(["view", str(path), "--html", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "space_probe: ur5 on a free-flying base" in text
    assert len(re.findall(r'"[A-Za-z0-9+/=]{40,}"', text)) > 50  # the commands, meshes included


def test_replay_inputs_refuses_an_unknown_root_joint() -> None:
    urdf = erd_urdf("ur5")
    t = np.zeros(1)
    rollout = model_rollout(urdf, t, np.zeros((1, 13)), 12, root_joint="wobbly")
    with pytest.raises(
        RolloutError, match="root_joint 'wobbly' is not one of planar, free, fixed; record"
    ):
        replay_inputs(rollout)
