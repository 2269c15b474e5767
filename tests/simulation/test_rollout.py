"""pa_osc.simulation.rollout: atomic save/load round trip, plain-numpy access, damaged files."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Rollout, RolloutError, Scenario, simulate
from pa_osc.simulation import CHANNELS, RolloutBuffer

EXTRA = {"counts": (3,), "current": (2,)}


@pytest.fixture(scope="module")
def pa2_stabilization(reference_scenario: Callable[[str], Scenario]) -> Scenario:
    return reference_scenario("pa2_stabilization")


@pytest.fixture(scope="module")
def simulated(pa2_stabilization: Scenario) -> Rollout:
    """A short real run (meta carries the URDF text)."""
    return simulate(pa2_stabilization.with_overrides(duration=0.05))


@pytest.fixture(scope="module")
def with_extras() -> Rollout:
    """A rollout from the buffer with random rows and two extra channels."""
    rng = np.random.default_rng(0)
    n, steps = 4, 25
    buffer = RolloutBuffer(steps + 5, n, extra=EXTRA)
    for k in range(steps):
        buffer.append(
            t=0.01 * k,
            q=rng.normal(size=n),
            dq=rng.normal(size=n),
            u=rng.normal(size=n - 1),
            tau_osc=rng.normal(size=n),
            x=rng.normal(size=2),
            x_des=rng.normal(size=2),
            err=rng.uniform(),
            p1=rng.normal() * 1e-12,
            sigma_min=rng.uniform(),
            qp_iters=int(rng.integers(1, 10)),
            qp_status=0,
            saturated=rng.uniform(size=n - 1) > 0.5,
            step_time=rng.uniform() * 1e-4,
            counts=rng.integers(0, 2**14, 3),
            current=rng.normal(size=2),
        )
    return buffer.freeze(meta={"source": "rig", "dt": 0.01, "nested": {"a": [1, 2]}})


def assert_same(loaded: Rollout, original: Rollout) -> None:
    for name in CHANNELS:
        a, b = getattr(loaded, name), getattr(original, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert set(loaded.extra) == set(original.extra)
    for name, value in original.extra.items():
        np.testing.assert_array_equal(loaded.extra[name], value, err_msg=name)
    for key, value in original.meta.items():
        assert loaded.meta[key] == json.loads(json.dumps(value)), key
    assert loaded.meta["format"] == "pa_osc.rollout"


@pytest.mark.parametrize("which", ["simulated", "with_extras"])
def test_save_load_round_trip_is_exact_and_atomic(
    tmp_path: Path, which: str, request: pytest.FixtureRequest
) -> None:
    original: Rollout = request.getfixturevalue(which)
    path = tmp_path / "run.npz"
    assert original.save(path) == path
    original.save(path)  # overwrite in place: still one file, no temporary left behind
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]
    loaded = Rollout.load(path)
    assert len(loaded) == len(original) and loaded.n == original.n
    assert_same(loaded, original)
    for name in CHANNELS:
        assert not getattr(loaded, name).flags.writeable, name
    for value in loaded.extra.values():
        assert not value.flags.writeable


def test_the_simulated_meta_rebuilds_the_arm(tmp_path: Path, simulated: Rollout) -> None:
    loaded = Rollout.load(simulated.save(tmp_path / "sim.npz"))
    assert "<robot" in loaded.meta["robot_urdf"]
    assert loaded.meta["scenario"] == "pa2_stabilization"
    assert loaded.meta["dt"] == pytest.approx(1e-3)
    assert loaded.meta["torque_limits"] == [[-10.0, -10.0], [10.0, 10.0]]
    assert loaded.n == 3 and len(loaded) == 51


def test_rollout_arrays_are_read_only_copies() -> None:
    t = np.arange(3.0)
    q = np.zeros((3, 3))
    channels = {name: np.zeros((3,)) for name in CHANNELS}
    channels.update(t=t, q=q)
    rollout = Rollout(**channels)
    t[0] = 99.0  # the rollout took a copy
    assert rollout.t[0] == 0.0
    for name in CHANNELS:
        with pytest.raises(ValueError):
            getattr(rollout, name)[0] = 1.0


def test_the_file_is_readable_with_plain_numpy(tmp_path: Path, with_extras: Rollout) -> None:
    path = with_extras.save(tmp_path / "run.npz")
    with np.load(path, allow_pickle=False) as data:
        assert set(CHANNELS) | {"meta", "extra/counts", "extra/current"} == set(data.files)
        np.testing.assert_array_equal(data["err"], with_extras.err)
        np.testing.assert_array_equal(data["extra/counts"], with_extras.extra["counts"])
        meta = json.loads(str(data["meta"][()]))
    assert meta["format"] == "pa_osc.rollout" and meta["source"] == "rig"


def test_to_frame_has_one_column_per_component(with_extras: Rollout) -> None:
    pytest.importorskip("pandas")
    frame = with_extras.to_frame()
    assert len(frame) == len(with_extras)
    assert {"t", "err", "p1", "q_1", "q_4", "u_3", "x_1", "x_2", "saturated_3"} <= set(frame)
    assert "q_5" not in frame and "u_4" not in frame
    np.testing.assert_array_equal(frame["q_2"].to_numpy(), with_extras.q[:, 1])
    np.testing.assert_array_equal(frame["err"].to_numpy(), with_extras.err)
    expected_columns = sum(
        1 if getattr(with_extras, name).ndim == 1 else getattr(with_extras, name).shape[1]
        for name in CHANNELS
    )
    assert frame.shape[1] == expected_columns


def test_summaries_match_direct_computation(with_extras: Rollout) -> None:
    err, t = with_extras.err, with_extras.t
    assert with_extras.final_error() == err[-1]
    assert with_extras.max_error_over_last(0.05) == pytest.approx(np.max(err[t >= t[-1] - 0.05]))
    assert with_extras.error_at(0.1) == err[10]
    assert with_extras.error_at(1e3) == err[-1]
    np.testing.assert_array_equal(with_extras.max_abs_u(), np.max(np.abs(with_extras.u), axis=0))
    assert with_extras.max_abs_p1() == np.max(np.abs(with_extras.p1))


# ------------------------------------------------------------- damaged files
def test_loading_a_missing_file_raises(tmp_path: Path) -> None:
    with pytest.raises(RolloutError, match="no such rollout file"):
        Rollout.load(tmp_path / "absent.npz")


@pytest.mark.parametrize("fraction", [0.5, 0.9, 0.1])
def test_loading_a_truncated_file_raises(
    tmp_path: Path, with_extras: Rollout, fraction: float
) -> None:
    path = with_extras.save(tmp_path / "run.npz")
    payload = path.read_bytes()
    path.write_bytes(payload[: int(len(payload) * fraction)])
    with pytest.raises(RolloutError, match=str(path)) as info:
        Rollout.load(path)
    assert "the file is damaged" in str(info.value)


def test_loading_a_file_with_a_corrupted_member_raises(tmp_path: Path, with_extras: Rollout):
    path = with_extras.save(tmp_path / "run.npz")
    payload = bytearray(path.read_bytes())
    middle = len(payload) // 2
    payload[middle : middle + 64] = bytes(64)  # zero a run of compressed bytes
    path.write_bytes(bytes(payload))
    with pytest.raises(RolloutError, match=str(path)):
        Rollout.load(path)


def test_loading_files_that_are_not_rollouts_raises(tmp_path: Path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("hello, not a rollout\n")
    with pytest.raises(RolloutError):
        Rollout.load(text)
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(RolloutError):
        Rollout.load(empty)
    plain = tmp_path / "plain.npz"
    np.savez(plain, a=np.arange(3))
    with pytest.raises(RolloutError, match="not a pa_osc rollout") as info:
        Rollout.load(plain)
    assert "damaged" not in str(info.value)  # a foreign file, not a broken one
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.array(json.dumps({"format": "someone.else"})))
    with pytest.raises(RolloutError, match=r"'someone\.else' is not 'pa_osc\.rollout'"):
        Rollout.load(other)
    partial = tmp_path / "partial.npz"
    np.savez(partial, meta=np.array(json.dumps({"format": "pa_osc.rollout"})), t=np.zeros(2))
    with pytest.raises(RolloutError, match="missing channels q, dq"):
        Rollout.load(partial)
    bad_meta = tmp_path / "bad_meta.npz"
    np.savez(bad_meta, meta=np.array("{not json"))
    with pytest.raises(RolloutError):
        Rollout.load(bad_meta)
    single = tmp_path / "single.npy"
    np.save(single, np.arange(4))
    with pytest.raises(RolloutError):
        Rollout.load(single)
    with pytest.raises(RolloutError):
        Rollout.load(tmp_path)  # a directory


def test_a_zip_of_something_else_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "archive.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("readme.txt", "not an array")
    with pytest.raises(RolloutError):
        Rollout.load(path)


def test_inconsistent_channels_and_a_full_buffer_raise() -> None:
    channels = {name: np.zeros(3) for name in CHANNELS}
    channels["err"] = np.zeros(2)
    with pytest.raises(RolloutError, match="'err' has 2 rows but 't' has 3"):
        Rollout(**channels)
    buffer = RolloutBuffer(1, 3)
    row = {name: 0 for name in CHANNELS}
    buffer.append(**row)
    with pytest.raises(RolloutError, match="buffer is full"):
        buffer.append(**row)
    assert len(buffer.freeze()) == 1


def test_metadata_that_is_not_json_is_refused_with_rollout_error(
    tmp_path: Path, pa2_stabilization: Scenario
) -> None:
    rollout = simulate(pa2_stabilization.with_overrides(duration=0.01))
    odd = dataclasses.replace(rollout, meta={**rollout.meta, "callback": print})
    with pytest.raises(RolloutError, match="cannot be stored as JSON"):
        odd.save(tmp_path / "odd.npz")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(("name", "duration"), [("pa2_tracking", 0.6), ("pa3_stabilization", 0.4)])
def test_the_lean_records_give_the_diagnostics_numbers(
    reference_scenario: Callable[[str], Scenario], name: str, duration: float
) -> None:
    """simulate records σ_min, ‖e‖ and the saturation for the whole run at once
    (RolloutBuffer.append_record + complete_records): the same numbers as each step's
    diagnostics, replayed through a fresh controller."""
    scenario = reference_scenario(name).with_overrides(duration=duration)
    rollout = simulate(scenario)
    controller = scenario.make_controller()
    saturated_steps = 0
    for k in range(len(rollout)):
        t = float(rollout.t[k])
        u = controller.torques(t, rollout.q[k], rollout.dq[k])
        d = controller.diagnostics()
        np.testing.assert_array_equal(u, rollout.u[k])
        assert rollout.err[k] == pytest.approx(d.err, rel=1e-12, abs=1e-15)
        # σ_min's closed form loses ~ε σ_max²/σ_min to cancellation in either order of sums
        assert rollout.sigma_min[k] == pytest.approx(d.sigma_min, rel=1e-6, abs=1e-10)
        np.testing.assert_array_equal(rollout.saturated[k], d.saturated)
        assert (rollout.p1[k], rollout.qp_iters[k], rollout.qp_status[k]) == (
            d.p1,
            d.qp_iterations,
            d.qp_status,
        )
        np.testing.assert_array_equal(rollout.x_des[k], d.x_des)
        saturated_steps += bool(d.saturated.any())
    assert saturated_steps > 0  # the saturation mask was exercised


def test_a_buffer_with_pending_records_refuses_to_freeze() -> None:
    from pa_osc.core.step_work import StepRecord

    buffer = RolloutBuffer(3, 3)
    record = StepRecord(
        0.0, np.zeros(2), np.zeros(3), (1.0, 0.0), (1.0, 0.5), 0.0, 1, 0, 1e-5,
        np.ones((2, 3)), np.array([2.0, 1.0, 0.5]),
    )  # fmt: skip
    buffer.append_record(np.zeros(3), np.zeros(3), record)
    with pytest.raises(RolloutError, match="complete_records"):
        buffer.freeze()
    buffer.complete_records(lambda u: np.abs(u) >= 1.0)
    rollout = buffer.freeze()
    assert rollout.err[0] == pytest.approx(0.5)
    assert rollout.sigma_min[0] == pytest.approx(0.0, abs=1e-12)  # Jx's rows are equal
