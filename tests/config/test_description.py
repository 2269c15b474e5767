"""pa_osc.config.robot, .urdf and .io: shipped configs, the generated URDF, its cache and
atomic writes."""

from __future__ import annotations

import io
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from pa_osc import Robot, RobotConfig
from pa_osc.config.io import atomic_write_bytes, atomic_write_text
from pa_osc.config.robot_params import LinkParams
from pa_osc.config.urdf import render_urdf, write_urdf

# (file, N, convention) as the configs are documented (docs/mathematics.md, Conventions)
SHIPPED = [
    ("pa2_y_cw.yaml", 3, "y_cw"),
    ("pa2.yaml", 3, "y_ccw"),
    ("pa3.yaml", 4, "y_ccw"),
    ("pa9.yaml", 10, "standard"),
]


@pytest.mark.parametrize(("filename", "n", "convention"), SHIPPED)
def test_shipped_configs_load(repo_root: Path, filename: str, n: int, convention: str) -> None:
    path = repo_root / "configs" / "robots" / filename
    raw = yaml.safe_load(path.read_text())
    robot = Robot.from_config(path)
    assert robot.n == n
    assert robot.config is not None
    assert robot.config.convention == convention
    assert robot.config.source == str(path)
    assert robot.name == raw["name"]
    u_min, u_max = robot.torque_limits
    np.testing.assert_array_equal(u_max, [raw["torque_limit"]] * (n - 1))
    np.testing.assert_array_equal(u_min, [-raw["torque_limit"]] * (n - 1))
    np.testing.assert_allclose(robot.link_lengths(), [link["length"] for link in raw["links"]])
    # where the arm points at q = 0: +x for standard, +y for the y_* conventions
    reach = sum(link["length"] for link in raw["links"])
    expected = (reach, 0.0) if convention == "standard" else (0.0, reach)
    np.testing.assert_allclose(robot.ee_position(np.zeros(n)), expected, atol=1e-12)


@pytest.mark.parametrize(("convention", "sign"), [("standard", 1), ("y_cw", -1), ("y_ccw", 1)])
def test_positive_q1_turns_the_documented_way(convention: str, sign: int) -> None:
    # counter-clockwise: the z component of (x(0) × x(δ)) is positive
    robot = Robot.from_config(RobotConfig.uniform(3, convention=convention))
    start = robot.ee_position(np.zeros(3))
    turned = robot.ee_position(np.array([0.1, 0.0, 0.0]))
    cross_z = start[0] * turned[1] - start[1] * turned[0]
    assert np.sign(cross_z) == sign


@pytest.fixture(scope="module")
def pa2_config() -> RobotConfig:
    links = tuple(
        LinkParams(mass=m, length=length, com=c, inertia=i)
        for m, length, c, i in [
            (1.5, 0.8, 0.3, 0.05),
            (0.7, 0.6, 0.25, 0.02),
            (0.4, 0.5, 0.2, 0.01),
        ]
    )
    return RobotConfig(
        name="pa2_test",
        convention="y_cw",
        links=links,
        torque_limits=(3.0, 2.0),
        reductions=(6.0, 2.0),
    )


@pytest.fixture(scope="module")
def pa2_urdf(pa2_config: RobotConfig) -> str:
    return render_urdf(pa2_config)


def test_generated_urdf_loads_in_yourdfpy(pa2_urdf: str, tmp_path: Path) -> None:
    yourdfpy = pytest.importorskip("yourdfpy")  # the optional extra `urdf`
    path = tmp_path / "pa2.urdf"
    path.write_text(pa2_urdf)
    from_file = yourdfpy.URDF.load(str(path), load_meshes=False)
    from_text = yourdfpy.URDF.load(io.StringIO(pa2_urdf), load_meshes=False)
    for urdf in (from_file, from_text):
        assert urdf.validate()
        assert urdf.actuated_joint_names == ["joint1", "joint2", "joint3"]
    # yourdfpy's forward kinematics is a third, independent reading of the URDF
    robot = Robot.from_urdf(pa2_urdf)
    q = np.array([0.4, -0.7, 1.2])
    from_text.update_cfg(q)
    tip = from_text.get_transform("ee", "base_link")[:2, 3]
    np.testing.assert_allclose(tip, robot.ee_position(q), atol=1e-12)


def test_generated_urdf_loads_in_pinocchio(pa2_urdf: str, pa2_config: RobotConfig) -> None:
    model = pin.buildModelFromXML(pa2_urdf)
    assert model.nq == model.nv == 3
    masses = [model.inertias[j].mass for j in range(1, model.njoints)]
    assert masses == [link.mass for link in pa2_config.links]
    np.testing.assert_array_equal(model.effortLimit, [0.0, 3.0, 2.0])


def test_transmissions_list_exactly_the_active_joints(
    pa2_urdf: str, pa2_config: RobotConfig
) -> None:
    # yourdfpy 0.0.60 has a transmission parser but never calls it, so read the XML
    root = ET.fromstring(pa2_urdf)
    joints = [element.get("name") for element in root.findall("transmission/joint")]
    assert len(root.findall("transmission")) == len(joints)
    assert joints == ["joint2", "joint3"]
    robot = Robot.from_config(pa2_config)
    assert [t.joint for t in robot.transmissions] == ["joint2", "joint3"]
    assert [t.reduction for t in robot.transmissions] == list(pa2_config.reductions)
    assert all(t.actuator for t in robot.transmissions)
    assert robot.passive_joint not in joints


@pytest.mark.parametrize("n", [3, 6])
def test_transmission_count_follows_n(n: int) -> None:
    robot = Robot.from_config(RobotConfig.uniform(n))
    assert [t.joint for t in robot.transmissions] == [f"joint{i}" for i in range(2, n + 1)]


def test_render_is_cached_by_content(
    pa2_config: RobotConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PA_OSC_CACHE", str(tmp_path))
    first = render_urdf(pa2_config)
    cached = list((tmp_path / "urdf").glob("*.urdf"))
    assert len(cached) == 1
    assert cached[0].read_text() == first
    # the second render is read from the cache file, not regenerated
    cached[0].write_text(first + "<!-- served from cache -->")
    assert render_urdf(pa2_config).endswith("<!-- served from cache -->")
    assert "served from cache" not in render_urdf(pa2_config, use_cache=False)
    # a changed parameter is a new cache entry
    heavier = RobotConfig(
        name=pa2_config.name,
        convention=pa2_config.convention,
        links=(LinkParams(2.0, 0.8, 0.3, 0.05), *pa2_config.links[1:]),
        torque_limits=pa2_config.torque_limits,
    )
    render_urdf(heavier)
    assert len(list((tmp_path / "urdf").glob("*.urdf"))) == 2
    assert not [p for p in (tmp_path / "urdf").iterdir() if p.suffix != ".urdf"]


def test_write_urdf_is_atomic_and_leaves_no_temporary_files(
    pa2_config: RobotConfig, tmp_path: Path
) -> None:
    target = tmp_path / "out" / "arm.urdf"
    write_urdf(pa2_config, target)
    write_urdf(pa2_config, target)  # replacing an existing file
    assert [p.name for p in target.parent.iterdir()] == ["arm.urdf"]
    assert Robot.from_urdf(target).n == 3


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path: Path) -> None:
    target = tmp_path / "file.txt"
    atomic_write_text(target, "old")
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "text is not bytes")  # type: ignore[arg-type]
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["file.txt"]


def test_uniform_rod_and_uniform_config() -> None:
    rod = LinkParams.uniform_rod(mass=2.0, length=3.0)
    assert rod.com == 1.5
    assert rod.inertia == pytest.approx(2.0 * 9.0 / 12)
    config = RobotConfig.uniform(5, convention="y_ccw", torque_limit=4.0)
    assert config.n == 5
    assert config.torque_limits == (4.0,) * 4
    assert config.reductions == (1.0,) * 4
    assert config.xacro_params()["efforts"] == [0.0, 4.0, 4.0, 4.0, 4.0]


def test_numpy_scalars_are_accepted_as_parameters() -> None:
    # regression: numpy floats used to reach yaml.safe_dump and crash the render
    link = LinkParams(np.float64(1.0), np.float64(1.0), np.float64(0.5), np.float64(0.1))
    config = RobotConfig(
        name="np_scalars",
        convention="standard",
        links=(link,) * 3,
        torque_limits=(np.float64(2.0),) * 2,
    )
    assert type(config.links[0].mass) is float
    assert Robot.from_config(config).n == 3


def test_atomic_write_gives_normal_permissions(tmp_path: Path) -> None:
    # mkstemp makes 0600 files; the result should look like any file open() creates
    reference = tmp_path / "plain.txt"
    reference.write_text("x")
    target = tmp_path / "atomic.txt"
    atomic_write_text(target, "x")
    assert target.stat().st_mode == reference.stat().st_mode
    target.chmod(0o640)
    atomic_write_text(target, "y")  # replacing keeps the existing mode
    assert stat.S_IMODE(target.stat().st_mode) == 0o640


def test_cache_file_stays_inside_the_cache_for_any_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "cache"
    monkeypatch.setenv("PA_OSC_CACHE", str(cache))
    config = RobotConfig.uniform(3, name=f"{tmp_path}/../escaped arm")
    text = render_urdf(config)
    (entry,) = (cache / "urdf").iterdir()
    assert entry.read_text() == text
    assert [p.name for p in tmp_path.iterdir()] == ["cache"]
    assert 'name="' + config.name + '"' in text  # the URDF keeps the name as given
