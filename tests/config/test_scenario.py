"""pa_osc.config.scenario: every shipped YAML loads; bad files are refused naming the file
and key."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pa_osc import ConfigError, Robot, Scenario
from pa_osc.config.expression import parse_expression
from pa_osc.config.robot import names_a_base
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, PDLaw
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.tasks import SetPoint, Sinusoid

ROOT = Path(__file__).resolve().parents[2]
# the PA^(N-1) scenarios; the floating-base ones (a cyclic robot) are in test_cyclic_*.py
SCENARIOS = sorted(
    path
    for path in (ROOT / "configs/scenarios").glob("*.yaml")
    if not names_a_base(path.parent / yaml.safe_load(path.read_text())["robot"])
)
PA3_STAB = ROOT / "configs/scenarios/pa3_stabilization.yaml"
PA2_TRACK = ROOT / "configs/scenarios/pa2_tracking.yaml"


def test_the_shipped_scenarios_are_all_found() -> None:
    names = {path.stem for path in SCENARIOS}
    for case in ("pa2_stabilization", "pa2_tracking", "pa3_stabilization", "pa3_tracking"):
        assert case in names and f"{case}_exact" in names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_scenario_loads(path: Path) -> None:
    raw = yaml.safe_load(path.read_text())
    scenario = Scenario.from_yaml(path)
    assert scenario.name == path.stem == raw["name"]
    assert scenario.source == str(path)
    n = scenario.robot.n
    assert scenario.q0.shape == (n,) and np.all(np.isfinite(scenario.q0))
    if "momentum" in raw:  # q̇0 = A⁺ p1 (docs/mathematics.md, "Non-zero momentum")
        M = np.asarray(scenario.robot.terms(scenario.q0, scenario.dq0).M)
        assert M[0] @ scenario.dq0 == pytest.approx(float(raw["momentum"]), abs=1e-14)
    else:
        np.testing.assert_array_equal(scenario.dq0, np.zeros(n))
    assert scenario.law == raw["law"]
    assert scenario.qp.mode == raw["qp"]["mode"]
    assert scenario.qp.r == pytest.approx(float(raw["qp"]["r"]))
    assert scenario.dt == pytest.approx(float(raw["dt"]))
    assert scenario.steps == round(float(raw["duration"]) / float(raw["dt"]))
    lower, upper = scenario.torque_limits
    assert lower.shape == upper.shape == (n - 1,)
    assert np.all(lower < 0) and np.all(upper > 0)
    controller = scenario.make_controller()
    assert isinstance(controller, OperationalSpaceController)
    assert isinstance(controller.law, PDLaw if raw["law"] == "pd" else InverseDynamicsLaw)
    u = controller.torques(0.0, scenario.q0, scenario.dq0)
    assert u.shape == (n - 1,)


def test_angle_expressions_and_degrees_are_parsed() -> None:
    scenario = Scenario.from_yaml(PA3_STAB)  # q0: [pi/2, pi, pi/8, pi/8]
    np.testing.assert_allclose(scenario.q0, [math.pi / 2, math.pi, math.pi / 8, math.pi / 8])
    assert scenario.secondary is not None
    assert scenario.secondary.joints == (0, 2, 3)  # 1-based in the file
    assert scenario.secondary.lower == (-math.pi,) * 3
    track = Scenario.from_yaml(PA2_TRACK)  # q0_deg: [100, 50, 20], omega: pi
    np.testing.assert_allclose(track.q0, np.deg2rad([100.0, 50.0, 20.0]))
    assert isinstance(track.task, Sinusoid) and track.task.omega == pytest.approx(math.pi)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("pi/8", math.pi / 8),
        ("-3*pi/4", -3 * math.pi / 4),
        (" 2 * pi - 1 ", 2 * math.pi - 1),
        ("+1.5", 1.5),
        ("1e-3", 1e-3),
        (2, 2.0),
        (0.25, 0.25),
    ],
)
def test_parse_expression_accepts_arithmetic_in_pi(text: Any, value: float) -> None:
    assert parse_expression(text) == pytest.approx(value, abs=1e-15)


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os')",
        "__import__('os').system('true')",
        "open('/etc/passwd')",
        "pi**2",
        "2*x",
        "e",
        "lambda: 1",
        "[1, 2]",
        "'pi'",
        "pi/",
        "1/0",
        "pi/(1 - 1)",
        "9" * 400,  # too large for a float
        True,
        None,
        [1.0],
    ],
)
def test_parse_expression_refuses_everything_else(text: Any) -> None:
    with pytest.raises(ConfigError, match="q0"):
        parse_expression(text, where="q0")


# --------------------------------------------------------------- YAML errors
def load_raw(path: Path) -> dict[str, Any]:
    data = yaml.safe_load(path.read_text())
    data["robot"] = str((path.parent / data["robot"]).resolve())  # the copy lives elsewhere
    return data


def write(tmp_path: Path, data: dict[str, Any], name: str = "case.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def refused(tmp_path: Path, data: dict[str, Any], *fragments: str) -> str:
    """Write ``data``, load it, and check the ConfigError names the file and the fragments."""
    path = write(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        Scenario.from_yaml(path)
    message = str(info.value)
    assert str(path) in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_a_faithful_copy_loads(tmp_path: Path) -> None:
    """The helpers themselves: an unmodified copy is accepted."""
    scenario = Scenario.from_yaml(write(tmp_path, load_raw(PA3_STAB)))
    assert scenario.name == "pa3_stabilization"


@pytest.mark.parametrize(
    ("section", "key"),
    [
        (None, "duraton"),
        ("task", "targte"),
        ("qp", "rho"),
        ("gains", "ki"),
        ("secondary", "gain"),
    ],
)
def test_unknown_keys_are_refused_naming_file_and_key(
    tmp_path: Path, section: str | None, key: str
) -> None:
    data = load_raw(PA3_STAB)
    (data if section is None else data[section])[key] = 1.0
    message = refused(tmp_path, data, f"unknown key {key!r}")
    if section is not None:
        assert f": {section}" in message
    assert "allowed keys are" in message


@pytest.mark.parametrize(
    ("section", "key"),
    [(None, "dt"), (None, "task"), ("task", "target"), ("gains", "kd"), ("secondary", "k0")],
)
def test_missing_required_keys_are_refused(tmp_path: Path, section: str | None, key: str) -> None:
    data = load_raw(PA3_STAB)
    del (data if section is None else data[section])[key]
    refused(tmp_path, data, f"missing required key {key!r}")


def test_q0_of_the_wrong_length_is_refused(tmp_path: Path) -> None:
    data = load_raw(PA3_STAB)
    data["q0"] = [0.1, 0.2, 0.3]
    refused(tmp_path, data, "q0: expected 4 numbers, got 3")


def test_q0_and_q0_deg_together_or_neither_are_refused(tmp_path: Path) -> None:
    data = load_raw(PA3_STAB)
    data["q0_deg"] = [0, 0, 0, 0]
    refused(tmp_path, data, "exactly one of 'q0'")
    del data["q0"], data["q0_deg"]
    refused(tmp_path, data, "exactly one of 'q0'")


def test_garbage_angle_in_the_file_is_refused(tmp_path: Path) -> None:
    data = load_raw(PA3_STAB)
    data["q0"] = ["pi/2", "__import__('os')", 0, 0]
    refused(tmp_path, data, "q0[1]", "__import__")


def test_non_finite_q0_is_refused(tmp_path: Path) -> None:
    data = load_raw(PA3_STAB)
    data["q0"] = [0.0, "1e400", 0.0, 0.0]  # parses to inf
    refused(tmp_path, data, "q0")


def test_a_secondary_task_with_the_pd_law_is_refused(tmp_path: Path) -> None:
    data = load_raw(PA3_STAB)
    data["law"] = "pd"
    refused(tmp_path, data, "secondary task needs the inverse-dynamics law")
    scenario = Scenario.from_yaml(PA3_STAB)
    with pytest.raises(ConfigError, match="law: id"):
        scenario.with_overrides(law="pd")


@pytest.mark.parametrize("limit", [0, -1.0, [10.0, 0.0, 10.0], [10.0, -3.0, 10.0]])
def test_non_positive_torque_limits_are_refused(tmp_path: Path, limit: Any) -> None:
    data = load_raw(PA3_STAB)
    data["torque_limit"] = limit
    refused(tmp_path, data, "torque_limit", "must be a finite number > 0", "bounds |u|")


@pytest.mark.parametrize("limit", [0.0, -2.0])
def test_non_positive_torque_limit_overrides_are_refused(limit: float) -> None:
    scenario = Scenario.from_yaml(PA3_STAB)
    with pytest.raises(ConfigError, match="torque"):
        scenario.with_overrides(torque_limit=limit)


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("law", "lqr", "law: 'lqr' is not one of pd, id"),
        ("dt", 0, "dt: must be a finite number > 0"),
        ("duration", -1, "duration: must be a finite number > 0"),
        ("dt", 30.0, "exceeds duration"),
        ("substeps", 0, "substeps"),
        ("substeps", "many", "substeps"),
        ("torque_limit", "lots", "torque_limit"),
    ],
)
def test_out_of_range_values_are_refused(tmp_path: Path, key: str, value: Any, fragment: str):
    data = load_raw(PA3_STAB)
    data[key] = value
    refused(tmp_path, data, fragment)


@pytest.mark.parametrize(
    ("key", "value"), [("mode", "magic"), ("r", -1.0), ("max_iter", 0), ("max_iter", 2.5)]
)
def test_bad_qp_values_are_refused_naming_the_file(tmp_path: Path, key: str, value: Any) -> None:
    data = load_raw(PA3_STAB)
    data["qp"][key] = value
    refused(tmp_path, data, "qp")


@pytest.mark.parametrize(
    ("field", "value"),
    [("joints", [0, 3]), ("joints", [1, 5]), ("type", "posture"), ("lower", [-1.0, -1.0])],
)
def test_bad_secondary_tasks_are_refused(tmp_path: Path, field: str, value: Any) -> None:
    data = load_raw(PA3_STAB)
    data["secondary"][field] = value
    refused(tmp_path, data, "secondary")


def test_unknown_task_type_is_refused(tmp_path: Path) -> None:
    data = load_raw(PA3_STAB)
    data["task"] = {"type": "circle", "radius": 1.0}
    refused(tmp_path, data, "'circle' is not one of setpoint, sinusoid, waypoints")


def test_unreadable_and_non_mapping_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        Scenario.from_yaml(tmp_path / "absent.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        Scenario.from_yaml(broken)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=str(listing)):
        Scenario.from_yaml(listing)


# ------------------------------------------------------- programmatic scenarios
@pytest.fixture(scope="module")
def pa2() -> Robot:
    return Robot.from_config(ROOT / "configs/robots/pa2.yaml")


def test_programmatic_scenario_and_overrides(pa2: Robot) -> None:
    scenario = Scenario(
        name="prog",
        robot=pa2,
        q0=[0.2, 0.3, 0.4],
        law="pd",
        kp=50.0,
        kd=[40.0, 30.0],
        task=SetPoint([1.0, 1.0]),
        duration=1.0,
        dt=1e-3,
    )
    np.testing.assert_array_equal(scenario.torque_limits[1], pa2.torque_limits[1])
    changed = scenario.with_overrides(
        target=(0.5, -1.0), mode="exact", r=7.0, torque_limit=[2.0, 3.0], kd=5.0
    )
    assert isinstance(changed.task, SetPoint)
    np.testing.assert_array_equal(changed.task.target, [0.5, -1.0])
    assert changed.qp.mode == "exact" and changed.qp.r == 7.0
    np.testing.assert_array_equal(changed.torque_limits[0], [-2.0, -3.0])
    np.testing.assert_array_equal(changed.torque_limits[1], [2.0, 3.0])
    np.testing.assert_array_equal(changed.kd, 5.0 * np.eye(2))
    # the original is untouched
    assert scenario.qp.mode == "paper" and isinstance(scenario.task, SetPoint)
    np.testing.assert_array_equal(scenario.task.target, [1.0, 1.0])
    with pytest.raises(ConfigError, match="unknown scenario override"):
        scenario.with_overrides(gain=3.0)
    with pytest.raises(ConfigError, match="q0: expected 3 numbers, got 2"):
        scenario.with_overrides(q0=[0.1, 0.2])


def test_programmatic_secondary_with_pd_is_refused(pa2: Robot) -> None:
    secondary = JointRangeObjective((0,), (-1.0,), (1.0,))
    with pytest.raises(ConfigError, match="inverse-dynamics law"):
        Scenario(
            name="bad",
            robot=pa2,
            q0=np.zeros(3),
            law="pd",
            kp=1.0,
            kd=1.0,
            task=SetPoint([1.0, 1.0]),
            duration=1.0,
            dt=1e-3,
            secondary=secondary,
        )


def test_scenario_configs_are_not_mutated_by_loading() -> None:
    raw = yaml.safe_load(PA3_STAB.read_text())
    before = copy.deepcopy(raw)
    Scenario.from_mapping(raw, base_dir=PA3_STAB.parent, source=str(PA3_STAB))
    assert raw == before


def test_programmatic_secondary_naming_a_missing_joint_is_refused(pa2: Robot) -> None:
    secondary = JointRangeObjective((0, 3), (-1.0, -1.0), (1.0, 1.0))  # joint 3 of 0..2
    with pytest.raises(ConfigError, match=r"joints \[0, 3\] \(0-based\).*0\.\.2"):
        Scenario(
            name="bad",
            robot=pa2,
            q0=np.zeros(3),
            law="id",
            kp=1.0,
            kd=1.0,
            task=SetPoint([1.0, 1.0]),
            duration=1.0,
            dt=1e-3,
            secondary=secondary,
        )


def test_the_paper_scenarios_state_the_papers_null_space_form() -> None:
    """The README's paper table runs the paper's law: τ0 = 0 (no damping) except in the
    `_kv` variant, and the plain Λ of eq. 20 (σ₀ = 0)."""
    paper = [p for p in SCENARIOS if p.name.startswith(("pa2_", "pa3_"))]
    assert len(paper) >= 10
    for path in paper:
        scenario = Scenario.from_yaml(path)
        law = scenario.make_law()
        if scenario.law == "pd":
            continue
        assert isinstance(law, InverseDynamicsLaw)
        expected = 1.0 if path.stem.endswith("_kv") else 0.0
        assert law.damping == expected, path.name
        assert law.sigma0 == 0.0, path.name  # pa2_tracking passes σ_min(J) = 3.5e-6


def test_null_space_and_sigma0_keys(tmp_path: Path) -> None:
    from pa_osc.core.laws import DEFAULT_NULL_SPACE_DAMPING, DEFAULT_SIGMA0

    data = load_raw(PA3_STAB)
    del data["null_space"], data["sigma0"]
    default = Scenario.from_yaml(write(tmp_path, data)).make_law()
    assert isinstance(default, InverseDynamicsLaw)
    assert default.damping == DEFAULT_NULL_SPACE_DAMPING
    assert default.sigma0 == DEFAULT_SIGMA0
    data.update(null_space_damping=3.5, sigma0="1/100")
    law = Scenario.from_yaml(write(tmp_path, data)).make_law()
    assert isinstance(law, InverseDynamicsLaw)
    assert (law.damping, law.sigma0) == (3.5, 0.01)
    data["secondary"]["kv"] = 1.0  # the old name with another value
    refused(tmp_path, data, "null_space_damping", "same gain")
    del data["secondary"]["kv"]
    data["null_space_damping"] = -1
    refused(tmp_path, data, "null_space_damping: ", "≥ 0")
    data["null_space"] = "none"
    refused(tmp_path, data, "null_space: ", "not both")
    del data["null_space_damping"]
    data["null_space"] = "off"
    refused(tmp_path, data, "null_space: ", "none")
    data["null_space"] = "none"
    data["sigma0"] = -0.1
    refused(tmp_path, data, "sigma0: ", "≥ 0")


def test_the_null_space_form_key(tmp_path: Path) -> None:
    """``null_space_form``: plain by default, dissipative on request (to the law and back
    through with_overrides), refused when misspelt and for the PD law."""
    data = load_raw(PA3_STAB)
    default = Scenario.from_yaml(write(tmp_path, data))
    assert default.null_space_form == "plain"
    assert default.make_law().null_space_form == "plain"  # type: ignore[attr-defined]
    data["null_space_form"] = "dissipative"
    scenario = Scenario.from_yaml(write(tmp_path, data))
    assert scenario.null_space_form == "dissipative"
    law = scenario.make_law()
    assert isinstance(law, InverseDynamicsLaw) and law.null_space_form == "dissipative"
    back = scenario.with_overrides(null_space_form="plain")
    assert back.make_law().null_space_form == "plain"  # type: ignore[attr-defined]
    data["null_space_form"] = "dissipate"
    refused(tmp_path, data, "null_space_form", "'plain' or 'dissipative'", "'dissipate'")
    data["null_space_form"] = "dissipative"
    data["law"] = "pd"
    del data["secondary"]
    message = refused(tmp_path, data, "null_space_form", "law: id", "PD law")
    assert "dissipative" in message
    data["null_space_form"] = "plain"  # the PD law's own: no effect, accepted
    assert isinstance(Scenario.from_yaml(write(tmp_path, data)).make_law(), PDLaw)
    # a URDF-based robot's scenario takes the key too (the formed law has both forms)
    space = load_raw(ROOT / "configs/scenarios/space_planar_track.yaml")
    space["null_space_form"] = "dissipative"
    law = Scenario.from_yaml(write(tmp_path, space, "space.yaml")).make_law()
    assert isinstance(law, InverseDynamicsLaw) and law.null_space_form == "dissipative"
    space["null_space_form"] = 1
    refused(tmp_path, space, "null_space_form", "'plain' or 'dissipative'")
