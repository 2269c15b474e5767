"""pa_osc.core.model: Pinocchio terms against an independent closed form and finite differences."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from pa_osc import Robot, Terms
from pa_osc.config.robot_params import CONVENTIONS
from tests.support.closed_form import ChainParams

SIZES = range(3, 9)
STATES_PER_ROBOT = 3
CLOSED_FORM_TOL = 1e-10  # relative to max(1, largest entry)
FD_STEP = 1e-6  # [s] along q̇
FD_TOL = 1e-6  # relative


@functools.cache
def random_chain(n: int, convention: str) -> tuple[ChainParams, Robot]:
    """Seeded random link parameters and the Robot generated from them (xacro → Pinocchio)."""
    rng = np.random.default_rng([n, CONVENTIONS.index(convention), 2021])
    params = ChainParams.random(rng, n)
    return params, Robot.from_config(params.config(convention))


def random_states(n: int, seed: int, count: int = STATES_PER_ROBOT):
    """``count`` seeded random states (q [rad], q̇ [rad/s])."""
    rng = np.random.default_rng([seed, n])
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)


def relative_error(value: np.ndarray, reference: np.ndarray) -> float:
    """max |value − reference| over max(1, max |reference|)."""
    scale = max(1.0, float(np.max(np.abs(reference))))
    return float(np.max(np.abs(np.asarray(value) - reference))) / scale


def central_difference(robot: Robot, q: np.ndarray, dq: np.ndarray, name: str) -> np.ndarray:
    """d/dt of ``Terms.<name>`` along q̇ by a central difference of step FD_STEP."""
    plus = getattr(robot.terms(q + FD_STEP * dq, dq), name)
    minus = getattr(robot.terms(q - FD_STEP * dq, dq), name)
    return (plus - minus) / (2 * FD_STEP)


@pytest.mark.parametrize("convention", CONVENTIONS)
@pytest.mark.parametrize("n", SIZES)
def test_terms_match_closed_form(n: int, convention: str) -> None:
    params, robot = random_chain(n, convention)
    for q, dq in random_states(n, seed=1):
        terms = robot.terms(q, dq)
        reference = params.terms(convention, q, dq)
        for name in ("M", "h", "Mdot", "x", "Jx", "dJx"):
            error = relative_error(getattr(terms, name), getattr(reference, name))
            assert error <= CLOSED_FORM_TOL, f"{name}: {error:.2e} (N={n}, {convention})"


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_tip_position_follows_the_convention_table(convention: str) -> None:
    # docs/mathematics.md "Conventions", written out with θ the absolute link angles
    params, robot = random_chain(4, convention)
    lengths = np.array(params.lengths)
    for q, _ in random_states(4, seed=2):
        theta = np.cumsum(q)
        sx, sy = lengths @ np.sin(theta), lengths @ np.cos(theta)
        cx, cy = lengths @ np.cos(theta), lengths @ np.sin(theta)
        expected = {"standard": (cx, cy), "y_cw": (sx, sy), "y_ccw": (-sx, sy)}[convention]
        np.testing.assert_allclose(robot.terms(q, 0 * q).x, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.ee_position(q), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("convention", CONVENTIONS)
@pytest.mark.parametrize("n", [3, 5, 8])
def test_time_derivatives_match_finite_differences(n: int, convention: str) -> None:
    _, robot = random_chain(n, convention)
    for q, dq in random_states(n, seed=3):
        terms = robot.terms(q, dq)
        for name, derivative in (("M", "Mdot"), ("Jx", "dJx")):
            numeric = central_difference(robot, q, dq, name)
            error = relative_error(getattr(terms, derivative), numeric)
            assert error <= FD_TOL, f"{derivative}: {error:.2e} (N={n}, {convention})"
        velocity = central_difference(robot, q, dq, "x")
        assert relative_error(terms.Jx @ dq, velocity) <= FD_TOL


@pytest.mark.parametrize("n", [3, 6])
def test_coriolis_matrix_structure(n: int) -> None:
    _, robot = random_chain(n, "y_ccw")
    data = robot.model.createData()
    for q, dq in random_states(n, seed=4):
        terms = robot.terms(q, dq)
        skew = terms.Mdot - 2 * terms.C
        np.testing.assert_allclose(skew, -skew.T, atol=1e-12)
        np.testing.assert_allclose(terms.h, terms.C @ dq, atol=1e-12)
        # RNEA at zero acceleration is an independent route to h (no gravity in the plane)
        np.testing.assert_allclose(terms.h, pin.rnea(robot.model, data, q, dq, 0 * q), atol=1e-10)
        np.testing.assert_allclose(terms.M, terms.M.T, atol=0)
        assert np.linalg.eigvalsh(terms.M)[0] > 0


@pytest.mark.parametrize("n", [3, 6, 30])
def test_inverse_inertia_is_the_inverse_of_M(n: int) -> None:
    # M⁻¹ comes from a Cholesky factorization of M on first access: it must be M's
    # inverse at this q, exactly symmetric, read-only
    _, robot = random_chain(n, "y_ccw")
    for q, dq in random_states(n, seed=6):
        terms = robot.terms(q, dq)
        other = robot.terms(-q, dq)  # the shared Pinocchio data now holds another state
        Minv = terms.Minv
        assert relative_error(Minv, np.linalg.inv(terms.M)) <= 1e-9
        np.testing.assert_array_equal(Minv, Minv.T)
        assert not Minv.flags.writeable
        assert terms.Minv is Minv
        assert relative_error(other.Minv @ other.M, np.eye(n)) <= 1e-9
        np.testing.assert_array_equal(robot.terms(q, dq, inverse_inertia=True).Minv, Minv)


def test_kinetic_energy_does_not_depend_on_q1() -> None:
    # the property the whole method rests on: q1 is cyclic, so M(q) ignores q1
    _, robot = random_chain(5, "standard")
    for q, dq in random_states(5, seed=5):
        shifted = q.copy()
        shifted[0] += 1.234
        np.testing.assert_allclose(robot.terms(shifted, dq).M, robot.terms(q, dq).M, atol=1e-12)


def test_actuation_limits_and_names_come_from_the_config() -> None:
    params, robot = random_chain(5, "y_cw")
    assert robot.n == 5
    np.testing.assert_array_equal(robot.B, np.vstack([np.zeros((1, 4)), np.eye(4)]))
    u_min, u_max = robot.torque_limits
    np.testing.assert_array_equal(u_max, [5.0] * 4)
    np.testing.assert_array_equal(u_min, [-5.0] * 4)
    assert robot.passive_joint == robot.joint_names[0]
    assert len(robot.joint_names) == 5
    assert robot.ee_frame == "ee"
    np.testing.assert_allclose(robot.link_lengths(), params.lengths, atol=1e-12)
    inner, outer = robot.reach()
    assert outer == pytest.approx(sum(params.lengths))
    assert inner == pytest.approx(max(0.0, 2 * max(params.lengths) - sum(params.lengths)))
    assert robot.name in robot.summary()


def test_joint_positions_end_at_the_tip() -> None:
    params, robot = random_chain(4, "standard")
    q = np.array([0.3, -0.4, 1.1, 0.2])
    points = robot.joint_positions(q)
    assert points.shape == (5, 2)
    np.testing.assert_allclose(points[0], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(points[-1], robot.ee_position(q), atol=1e-15)
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(points, axis=0), axis=1), params.lengths, atol=1e-12
    )


@pytest.mark.parametrize(
    ("q", "dq", "phrase"),
    [
        (np.zeros(4), np.zeros(4), r"must have shape \(3,\)"),
        (np.zeros(3), np.zeros((3, 1)), r"must have shape \(3,\)"),
        (np.zeros(2), np.zeros(3), r"must have shape \(3,\)"),
        ([0.0, "a", 1.0], np.zeros(3), r"arrays of 3 numbers \(shape \(3,\)\)"),
        (np.array([0.0, np.nan, 0.0]), np.zeros(3), "must be finite"),
        (np.zeros(3), np.array([0.0, 0.0, np.inf]), "must be finite"),
    ],
)
def test_terms_refuses_wrong_shapes_and_non_finite_states(q, dq, phrase: str) -> None:
    from pa_osc.errors import ModelError

    _, robot = random_chain(3, "standard")
    with pytest.raises(ModelError, match=phrase):
        robot.terms(q, dq)


def test_terms_hold_no_pinocchio_objects_and_minv_is_reentrant() -> None:
    # the deferred M⁻¹ is a function of M alone: another state computed in between on the
    # robot's shared pin.Data (or a copy made before the access) cannot change it
    import copy
    import dataclasses
    import pickle

    _, robot = random_chain(4, "y_cw")
    q, dq = np.array([0.3, -0.2, 0.9, 0.1]), np.array([0.5, 0.1, -0.3, 0.2])
    terms = robot.terms(q, dq)
    copies = [copy.deepcopy(terms), pickle.loads(pickle.dumps(terms))]
    robot.terms(-q, 2 * dq, inverse_inertia=True)  # the shared data now holds another state
    values = [*vars(terms).values(), *(getattr(terms, f.name) for f in dataclasses.fields(terms))]
    assert not any(type(v).__module__.startswith("pinocchio") for v in values)
    Minv = terms.Minv
    for other in copies:
        np.testing.assert_array_equal(other.Minv, Minv)
    np.testing.assert_array_equal(robot.terms(q, dq, inverse_inertia=True).Minv, Minv)
    assert relative_error(Minv @ terms.M, np.eye(4)) <= 1e-12
    with pytest.raises(dataclasses.FrozenInstanceError):
        terms.M = terms.M  # type: ignore[misc]


def test_terms_are_copies_of_the_inputs() -> None:
    _, robot = random_chain(3, "standard")
    q, dq = np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 0.5])
    terms: Terms = robot.terms(q, dq)
    q[0] = 9.0
    assert terms.q[0] == 0.1
    assert terms.n == 3


@pytest.mark.parametrize("filename", ["pa2_y_cw.yaml", "pa2.yaml", "pa3.yaml", "pa9.yaml"])
def test_shipped_configs_match_closed_form(repo_root: Path, filename: str) -> None:
    path = repo_root / "configs" / "robots" / filename
    raw = yaml.safe_load(path.read_text())
    links = raw["links"]
    params = ChainParams(
        masses=tuple(link["mass"] for link in links),
        lengths=tuple(link["length"] for link in links),
        coms=tuple(link["com"] for link in links),
        inertias=tuple(link["inertia"] for link in links),
    )
    robot = Robot.from_config(path)
    for q, dq in random_states(robot.n, seed=6):
        terms = robot.terms(q, dq)
        reference = params.terms(raw["convention"], q, dq)
        for name in ("M", "h", "x", "Jx"):
            assert relative_error(getattr(terms, name), getattr(reference, name)) <= CLOSED_FORM_TOL


# ----------------------------------------------------------- COM anywhere in the link frame


@pytest.mark.parametrize("convention", CONVENTIONS)
@pytest.mark.parametrize("n", [3, 4, 6])
def test_coms_anywhere_match_closed_form_and_finite_differences(n: int, convention: str) -> None:
    """COMs behind the joint, beyond the end and off the axis: M, h, Ṁ, J̇x exact."""
    rng = np.random.default_rng([n, CONVENTIONS.index(convention), 22])
    params = ChainParams.random(rng, n, anywhere=True)
    assert params.coms_y is not None and min(params.coms) < 0 < max(np.abs(params.coms_y))
    assert params.coms[-1] > params.lengths[-1]
    robot = Robot.from_config(params.config(convention))
    for q, dq in random_states(n, seed=4):
        terms = robot.terms(q, dq)
        reference = params.terms(convention, q, dq)
        for name in ("M", "h", "Mdot", "x", "Jx", "dJx"):
            error = relative_error(getattr(terms, name), getattr(reference, name))
            assert error <= CLOSED_FORM_TOL, f"{name}: {error:.2e} (N={n}, {convention})"
        for name, derivative in (("M", "Mdot"), ("Jx", "dJx")):
            numeric = central_difference(robot, q, dq, name)
            error = relative_error(getattr(terms, derivative), numeric)
            assert error <= FD_TOL, f"{derivative}: {error:.2e} (N={n}, {convention})"


COM_FORMS = {
    # a counterweight behind the joint, a COM beyond the end, one off the axis
    "behind the joint": ([-0.15, 0.5, 0.5], [0.0, 0.0, 0.0]),
    "beyond the end": ([0.5, 1.4, 0.5], [0.0, 0.0, 0.0]),
    "off the axis": ([0.5, [0.4, 0.2], [0.3, -0.25]], [0.0, 0.2, -0.25]),
}


@pytest.mark.parametrize("form", list(COM_FORMS))
@pytest.mark.parametrize("convention", CONVENTIONS)
def test_a_robot_config_takes_the_com_anywhere(tmp_path: Path, form: str, convention: str) -> None:
    coms, side = COM_FORMS[form]
    links = [
        {"mass": m, "length": 1.0, "com": c, "inertia": i}
        for m, c, i in zip([1.0, 2.0, 0.5], coms, [0.08, 0.1, 0.03], strict=True)
    ]
    path = tmp_path / "robot.yaml"
    data = {"name": "anywhere", "convention": convention, "torque_limit": 10.0, "links": links}
    path.write_text(yaml.safe_dump(data))
    robot = Robot.from_config(path)
    assert robot.config is not None
    # the config reads back as written: a number on the axis, [x, y] off it
    assert [lk["com"] for lk in robot.config.to_mapping()["links"]] == coms
    x = [c[0] if isinstance(c, list) else c for c in coms]
    params = ChainParams((1.0, 2.0, 0.5), (1.0,) * 3, tuple(x), (0.08, 0.1, 0.03), tuple(side))
    for q, dq in random_states(3, seed=5):
        terms, reference = robot.terms(q, dq), params.terms(convention, q, dq)
        for name in ("M", "h", "Mdot", "x", "Jx", "dJx"):
            assert relative_error(getattr(terms, name), getattr(reference, name)) <= CLOSED_FORM_TOL


def _rotation(rpy: tuple[float, float, float]) -> np.ndarray:
    """The URDF's R = Rz(yaw) Ry(pitch) Rx(roll), written out (independent of Pinocchio)."""
    (cr, sr), (cp, sp), (cy, sy) = ((np.cos(a), np.sin(a)) for a in rpy)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def test_a_urdf_with_offset_coms_and_rotated_inertias_loads_exactly() -> None:
    """<inertial><origin xyz="x y z" rpy="…"/>: the planar dynamics see the COM's (x, y)
    and the z-z entry of the inertia turned into the link frame, R I Rᵀ."""
    coms = [(-0.2, 0.1, 0.05), (0.6, -0.3, 0.0), (1.2, 0.25, -0.1)]
    rpys = [(0.3, -0.2, 0.7), (0.0, 0.0, 1.1), (-0.5, 0.4, 0.0)]
    tensors = [(0.02, 0.05, 0.09, 0.003), (0.01, 0.03, 0.04, -0.002), (0.05, 0.05, 0.07, 0.0)]
    masses, lengths = [1.5, 0.8, 1.2], [1.0, 0.7, 0.9]
    links, joints = [], []
    for i in range(3):
        (x, y, z), (r, p, w), (ixx, iyy, izz, ixy) = coms[i], rpys[i], tensors[i]
        links.append(
            f'<link name="l{i + 1}"><inertial><origin xyz="{x} {y} {z}" rpy="{r} {p} {w}"/>'
            f'<mass value="{masses[i]}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="0" '
            f'iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>'
        )
        parent = "base" if i == 0 else f"l{i}"
        offset = 0.0 if i == 0 else lengths[i - 1]
        effort = 0 if i == 0 else 5
        joints.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i + 1}"/><origin xyz="{offset} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit effort="{effort}" velocity="100" lower="-100" upper="100"/></joint>'
        )
    tip = (
        f'<joint name="tip" type="fixed"><parent link="l3"/><child link="ee"/>'
        f'<origin xyz="{lengths[2]} 0 0"/></joint><link name="ee"/>'
    )
    urdf = f'<robot name="offset"><link name="base"/>{"".join(links + joints)}{tip}</robot>'
    robot = Robot.from_urdf(urdf)
    izz = []
    for (ixx, iyy, izz_, ixy), rpy in zip(tensors, rpys, strict=True):
        tensor = np.array([[ixx, ixy, 0.0], [ixy, iyy, 0.0], [0.0, 0.0, izz_]])
        izz.append(float((_rotation(rpy) @ tensor @ _rotation(rpy).T)[2, 2]))
    params = ChainParams(
        tuple(masses),
        tuple(lengths),
        tuple(c[0] for c in coms),
        tuple(izz),
        tuple(c[1] for c in coms),
    )
    for q, dq in random_states(3, seed=7):
        terms, reference = robot.terms(q, dq), params.terms("standard", q, dq)
        for name in ("M", "h", "Mdot", "x", "Jx", "dJx"):
            assert relative_error(getattr(terms, name), getattr(reference, name)) <= CLOSED_FORM_TOL
