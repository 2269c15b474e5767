"""``pa-osc rig identify`` end to end on synthetic logs in the rig-log format, and every
refused input (exit 2, one line, no traceback)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Robot, RobotConfig
from pa_osc.cli import main, rig_identify
from pa_osc.config.rig import load_rig
from pa_osc.identification import (
    base_parameters,
    dynamic_parameters,
    filtering,
    fit,
    physical,
    report,
)
from pa_osc.simulation import Friction
from tests.support.identification_data import excite, write_rig_log

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs/rigs/pa2_rig.yaml"
TRUE = ROOT / "configs/robots/pa2_rig_true.yaml"


@pytest.fixture(scope="module")
def true_plant() -> tuple[Robot, Friction]:
    """The twin's true plant (pa2_rig_true.yaml: the estimate off by up to ±20 %)."""
    robot = Robot.from_config(TRUE)
    friction = robot.config.friction
    return robot, Friction(viscous=friction.viscous, coulomb=friction.coulomb, smoothing=0.02)


@pytest.fixture(scope="module")
def excite_log(tmp_path_factory: pytest.TempPathFactory, true_plant) -> Path:
    """A 12 s excitation of the true plant, logged with the estimate's URDF (as the rig
    logs it) and the twin's record of the truth (meta['twin'])."""
    robot, friction = true_plant
    estimate = load_rig(RIG).robot
    run = excite(robot, friction, duration=12.0)
    truth = {
        "links": [
            {"mass": lk.mass, "com": lk.com, "inertia": lk.inertia} for lk in robot.config.links
        ],
        "friction": {"viscous": list(friction.viscous), "coulomb": list(friction.coulomb)},
    }
    path = tmp_path_factory.mktemp("identify") / "excite.npz"
    return write_rig_log(path, estimate, run, meta={"twin": truth, "emulated": True})


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(["rig", "identify", *args])
    except SystemExit as exit_:  # argparse refuses before the handler runs
        code = exit_.code
    captured = capsys.readouterr()
    return int(code or 0), captured.out, captured.err


def test_identify_prints_the_fit_and_writes_a_robot_config_that_loads(
    excite_log: Path, true_plant, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "identified.yaml"
    code, printed, err = _run(
        [str(excite_log), "--rig", str(RIG), "-o", str(out), "--delay", "0"], capsys
    )
    assert code == 0, err
    assert "zero-phase Butterworth (order 4) at 10 Hz; torque 0 ms" in printed
    assert "residual torque RMS per joint" in printed and "condition number" in printed
    assert "Izz_1R" in printed and "error" in printed and "largest error vs truth" in printed
    worst = float(printed.split("largest error vs truth: ")[1].split(" %")[0])
    assert worst < 1.0  # percent, noise-free angles (0.3 % measured)
    robot = Robot.from_config(out)  # loads as it is
    true_robot, friction = true_plant
    config = robot.config
    assert [lk.length for lk in config.links] == [lk.length for lk in true_robot.config.links]
    np.testing.assert_allclose(config.friction.viscous, friction.viscous, rtol=0.02)
    np.testing.assert_allclose(config.friction.coulomb, friction.coulomb, rtol=0.02)
    # the written links have the true plant's base parameters
    base = base_parameters(robot.model)
    rows = [k for k, name in enumerate(base.names()) if name.startswith(("Izz", "mx"))]
    mine = base.of(dynamic_parameters(robot.model))[rows]
    theirs = base.of(dynamic_parameters(true_robot.model))[rows]
    np.testing.assert_allclose(mine, theirs, rtol=1e-2)
    assert config.torque_limits == load_rig(RIG).robot.config.torque_limits


def test_two_logs_are_identified_together(
    excite_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "two.yaml"
    code, printed, err = _run(
        [str(excite_log), str(excite_log), "--rig", str(RIG), "-o", str(out), "--cutoff", "15"],
        capsys,
    )
    assert code == 0, err
    single = len(np.load(excite_log)["t"]) - 2 * filtering.edge_samples(np.arange(2) * 0.002, 15)
    assert f"\n{2 * single} samples" in printed
    assert RobotConfig.from_yaml(out).name == "pa2_rig_identified"


def test_the_cli_defaults_are_the_librarys() -> None:
    assert rig_identify.DEFAULT_CUTOFF == filtering.DEFAULT_CUTOFF
    assert rig_identify.MAX_CONDITION == fit.MAX_CONDITION
    assert rig_identify.DEFAULT_BOUND == physical.DEFAULT_BOUND
    assert rig_identify.MAX_RESIDUAL == report.MAX_RESIDUAL


def _foreign_log(path: Path) -> Path:
    """A log of the 4-joint pa3 arm."""
    robot = Robot.from_config(ROOT / "configs/robots/pa3.yaml")
    steps = 2000
    run = {
        "t": np.arange(steps) * 0.002,
        "q": np.zeros((steps, 4)),
        "dq": np.zeros((steps, 4)),
        "u": np.zeros((steps, 3)),
    }
    return write_rig_log(path, robot, run)


def _still_log(path: Path) -> Path:
    """The rig's arm barely moving: joint 3 alone, one small sinusoid."""
    robot = load_rig(RIG).robot
    t = np.arange(6000) * 0.002
    q = np.zeros((t.size, 3))
    q[:, 2] = 0.01 * np.sin(2 * np.pi * t)
    u = np.zeros((t.size, 2))
    u[:, 1] = -1e-4 * np.sin(2 * np.pi * t)
    return write_rig_log(path, robot, {"t": t, "q": q, "dq": np.zeros_like(q), "u": u})


def _dry_log(path: Path, excite_log: Path) -> Path:
    with np.load(excite_log) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"][()]))
    arrays["meta"] = np.array(json.dumps({**meta, "dry_run": True}))
    np.savez(path, **arrays)
    return path


BAD = [
    ("missing", lambda d, e: d / "nope.npz", "nope.npz: no such file"),
    ("text", lambda d, e: _write(d / "log.npz", "hello"), "cannot read it as an .npz"),
    ("no meta", lambda d, e: _npz(d / "plain.npz"), "no 'meta' entry"),
    ("foreign arm", lambda d, e: _foreign_log(d / "pa3.npz"), "was recorded on another arm"),
    ("dry run", lambda d, e: _dry_log(d / "dry.npz", e), "a dry run"),
]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _npz(path: Path) -> Path:
    np.savez(path, t=np.zeros(3))
    return path


@pytest.mark.parametrize(("case", "make", "phrase"), BAD, ids=[b[0] for b in BAD])
def test_a_bad_log_exits_2_with_one_line(
    case, make, phrase: str, excite_log: Path, tmp_path: Path, capsys
) -> None:
    log = make(tmp_path, excite_log)
    out = tmp_path / "out.yaml"
    code, _, err = _run([str(log), "--rig", str(RIG), "-o", str(out)], capsys)
    assert code == 2
    assert phrase in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "phrase"),
    [
        (["-o", "{tmp}/folder.yaml"], "is a folder"),
        (["-o", "{tmp}/x.txt"], "is not one of .yaml, .yml"),
        (["-o", "{tmp}/x.yaml", "--bound", "1.5"], "must lie in (0, 1)"),
        (["-o", "{tmp}/x.yaml", "--cutoff", "-3"], "must be a positive number"),
        (["-o", "{tmp}/x.yaml", "--cutoff", "400"], "below half the log's sample rate"),
        (["-o", "{tmp}/x.yaml", "--current", "amps"], "invalid choice"),
        (["-o", "{tmp}/x.yaml", "--rig", str(ROOT / "nope.yaml")], "nope.yaml"),
    ],
)
def test_bad_options_exit_2(
    extra: list[str], phrase: str, excite_log: Path, tmp_path: Path, capsys
) -> None:
    (tmp_path / "folder.yaml").mkdir()
    args = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    if "--rig" not in args:
        args += ["--rig", str(RIG)]
    code, _, err = _run([str(excite_log), *args], capsys)
    assert code == 2
    assert phrase in err and "Traceback" not in err


def test_the_default_delay_is_the_rigs_latency_rounded_to_the_twins_physics_step() -> None:
    from pa_osc.identification.logs import default_delay

    emulator = load_rig(RIG).emulator  # 0.5 ms encoder, 0.2 ms command, 0.5 ms physics step
    assert default_delay(emulator, emulated=False, timed=False) == pytest.approx(7e-4)
    assert default_delay(emulator, emulated=True, timed=False) == pytest.approx(1e-3)
    # a log with the real times: the angle's sample time is known, only the command waits
    assert default_delay(emulator, emulated=False, timed=True) == pytest.approx(2e-4)
    assert default_delay(emulator, emulated=True, timed=True) == pytest.approx(5e-4)


def test_the_truth_takes_the_plants_own_lengths_and_identify_notes_a_difference(
    excite_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A twin whose plant has other link lengths than the model: the truth is built with the
    plant's lengths (meta['twin']['links'][i]['length']), and `rig identify` says that the
    fit takes the model's lengths as known."""
    from pa_osc.config.robot_params import LinkParams
    from pa_osc.identification import link_parameters
    from pa_osc.identification import logs as rig_logs

    data = dict(np.load(excite_log))
    meta = json.loads(str(data["meta"][()]))
    longer = [0.22, 0.2, 0.15]
    for link, length in zip(meta["twin"]["links"], longer, strict=True):
        link["length"] = length
    data["meta"] = np.array(json.dumps(meta))
    log = tmp_path / "longer.npz"
    np.savez(log, **data)
    model_lengths = [0.2, 0.2, 0.15]
    truth = rig_logs.truth_parameters(meta, model_lengths)
    assert rig_logs.truth_lengths(meta) == longer
    links = [
        LinkParams(mass=lk["mass"], length=lk["length"], com=lk["com"], inertia=lk["inertia"])
        for lk in meta["twin"]["links"]
    ]
    np.testing.assert_array_equal(truth[: -2 * len(links)], link_parameters(links))
    # the full θ (per link, about its own joint) does not depend on the lengths: only the
    # base combinations (Izz_1 + l_1² (m_2 + m_3), ...) do, and those take the model's
    bare = {**meta["twin"], "links": [{k: v for k, v in lk.items() if k != "length"}
                                      for lk in meta["twin"]["links"]]}  # fmt: skip
    np.testing.assert_array_equal(truth, rig_logs.truth_parameters({"twin": bare}, model_lengths))
    code, printed, err = _run([str(log), "--rig", str(RIG), "-o", str(tmp_path / "o.yaml")], capsys)
    assert code == 0, err
    assert "link lengths are taken as known" in printed and "differ by up to 20 mm" in printed
    code, printed, err = _run(
        [str(excite_log), "--rig", str(RIG), "-o", str(tmp_path / "p.yaml")], capsys
    )
    assert code == 0, err
    assert "taken as known" not in printed  # no lengths recorded: the model's


def _edited(path: Path, excite_log: Path, *, rows: slice = slice(None), meta=None, amps=None):
    """A copy of ``excite_log`` cut to ``rows``, with extra metadata and other currents."""
    with np.load(excite_log) as data:
        arrays = {k: data[k] for k in data.files}
    logged = json.loads(str(arrays["meta"][()]))
    arrays["meta"] = np.array(json.dumps({**logged, **(meta or {})}))
    steps = arrays["t"].shape[0]
    for key, value in arrays.items():
        if key != "meta" and value.ndim and value.shape[0] == steps:
            arrays[key] = value[rows]
    if amps is not None:
        arrays["extra/current_cmd"] = amps(arrays["extra/current_cmd"])
    np.savez(path, **arrays)
    return path


def _shuffled(amps: np.ndarray) -> np.ndarray:
    """The currents in a random order: torques that belong to no angles of the log."""
    return amps[np.random.default_rng(3).permutation(amps.shape[0])]


STOPPED = {"fault": {"kind": "signal", "t": 4.5, "message": "SIGTERM", "device": ""}}
UNTRUSTED = [
    ("stopped", lambda d, e: _edited(d / "stopped.npz", e, meta=STOPPED),
     ["stopped by a signal at t = 4.5 s", "record it again to the end with `pa-osc rig excite`"]),
    ("recovered", lambda d, e: _edited(d / "rec.npz", e, meta={"complete": False}),
     ["recovered from a crashed run's journal", "`pa-osc rig excite`"]),
    ("short", lambda d, e: _edited(d / "short.npz", e, rows=slice(0, 3000)),
     ["too short to identify (at least 10 s)", "--duration 30"]),
    ("still", lambda d, e: _still_log(d / "still.npz"),
     ["too little excitation", "condition number is", "pa-osc rig excite"]),
    ("shuffled torque", lambda d, e: _edited(d / "shuffled.npz", e, amps=_shuffled),
     ["the fit explains too little of the torque", "residual RMS / measured RMS joint 2",
      "--cutoff", "`pa-osc rig excite`"]),
]  # fmt: skip


@pytest.mark.parametrize(("case", "make", "phrases"), UNTRUSTED, ids=[u[0] for u in UNTRUSTED])
def test_a_log_that_cannot_identify_is_refused_with_exit_1_unless_forced(
    case, make, phrases: list[str], excite_log: Path, tmp_path: Path, capsys
) -> None:
    log = make(tmp_path, excite_log)
    out = tmp_path / "out.yaml"
    code, _, err = _run([str(log), "--rig", str(RIG), "-o", str(out)], capsys)
    assert code == 1, err
    assert err.startswith("pa-osc rig identify: refused, nothing written: ")
    for phrase in phrases:
        assert phrase in err
    assert "give --force to write it anyway" in err and "Traceback" not in err
    assert not out.exists()
    code, printed, err = _run([str(log), "--rig", str(RIG), "-o", str(out), "--force"], capsys)
    if case == "still":  # rank deficient: nothing to write even when forced
        assert code == 1 and "infinite (rank deficient)" in err and not out.exists()
        return
    assert code == 0, err
    assert "WARNING (--force): " in printed and phrases[0] in printed
    text = out.read_text()
    header = [line for line in text.splitlines() if line.startswith("# WARNING (written with")]
    assert header and phrases[0] in " ".join(header)
    RobotConfig.from_yaml(out)  # still a robot config


@pytest.fixture(scope="module")
def good_fit(excite_log: Path):
    """The fit of the synthetic excitation and its physical links (both to be trusted)."""
    from pa_osc.identification import logs as rig_logs

    config = load_rig(RIG)
    log = rig_logs.read_rig_log(excite_log)
    data = rig_logs.samples(log, config.motors, cutoff=10.0, smoothing=0.02)
    result = fit.identify(
        config.robot.model, data.q, data.dq, data.ddq, data.tau, smoothing=0.02, sign=data.sign
    )
    links = physical.fit_links(result.base, result.estimate, config.robot.config.links)
    return result, links


def test_a_trusted_fit_has_no_problems_and_each_check_names_its_cause(good_fit) -> None:
    import dataclasses

    result, links = good_fit
    limits = {"max_condition": 1000.0, "bound": 0.5}
    assert report.problems(result, links, **limits) == []
    rows = result.base.friction_rows
    # a viscous coefficient far below zero
    estimate = result.estimate.copy()
    estimate[rows[1]] = -10 * result.std[rows[1]] - 1e-4
    negative = dataclasses.replace(result, estimate=estimate)
    (message,) = report.problems(negative, links, **limits)
    assert message.startswith(f"negative friction: {result.names[rows[1]]} = -")
    assert "--duration 30" in message
    # a negative value within its noise is not refused
    estimate[rows[1]] = -0.5 * result.std[rows[1]]
    assert report.problems(dataclasses.replace(result, estimate=estimate), links, **limits) == []
    # on a bound
    bounded = dataclasses.replace(links, at_bound=("mass_1", "com_3"))
    (message,) = report.problems(result, bounded, **limits)
    assert "link parameters on their bounds (±0.5 of the estimate): mass_1, com_3" in message
    assert "--bound" in message
    # the condition number above the limit (under --force the fit goes on)
    (message,) = report.problems(result, links, max_condition=1.0, bound=0.5)
    assert message.startswith("too little excitation: the base regressor's condition number")
    # the residual: the share of torque the fit leaves
    worse = dataclasses.replace(result, residual_rms=result.torque_rms * 0.5)
    (message,) = report.problems(worse, links, **limits)
    assert "residual RMS / measured RMS joint 2 0.5, joint 3 0.5 (at most 0.2)" in message
