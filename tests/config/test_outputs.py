"""Output paths checked before work (pa_osc.config.outputs) and rollouts that never get lost."""

from __future__ import annotations

import errno
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Rollout, RolloutError
from pa_osc.config import io as config_io
from pa_osc.config.outputs import check_output, write_with_fallback
from pa_osc.errors import OutputError, PaOscError
from pa_osc.simulation import RolloutBuffer


def _rollout(steps: int = 6, n: int = 3, nan_from: int | None = None) -> Rollout:
    buffer = RolloutBuffer(steps, n)
    for k in range(steps):
        q = np.full(n, 0.1 * k)
        if nan_from is not None and k >= nan_from:
            q[1] = np.nan
        buffer.append(
            t=0.01 * k,
            q=q,
            dq=np.zeros(n),
            u=np.zeros(n - 1),
            tau_osc=np.zeros(n),
            x=np.zeros(2),
            x_des=np.ones(2),
            err=1.0,
            p1=0.0,
            sigma_min=1.0,
            qp_iters=1,
            qp_status=0,
            saturated=np.zeros(n - 1, bool),
            step_time=1e-5,
        )
    return buffer.freeze({"scenario": "unit"})


def test_check_output_accepts_a_new_file_in_a_new_folder(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "run.npz"
    assert check_output(target, what="--out") == target
    assert target.parent.is_dir()
    assert list(target.parent.iterdir()) == []  # the probe is gone


@pytest.mark.parametrize(
    ("make", "phrase"),
    [
        (lambda tmp: tmp, "is a folder"),
        (lambda tmp: tmp / "plain.txt" / "run.npz", "cannot create a file"),
        (lambda tmp: Path("/proc/pa_osc_no_such_dir/run.npz"), "cannot create a file"),
    ],
    ids=["folder", "parent-is-a-file", "read-only-fs"],
)
def test_check_output_refuses_unwritable_paths(tmp_path: Path, make, phrase: str) -> None:
    (tmp_path / "plain.txt").write_text("x")
    with pytest.raises(OutputError, match=phrase) as caught:
        check_output(make(tmp_path), what="--out")
    assert isinstance(caught.value, PaOscError)
    assert "--out" in str(caught.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_check_output_refuses_a_read_only_folder(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="choose a writable folder"):
            check_output(folder / "run.npz")
    finally:
        folder.chmod(0o700)


def test_check_output_refuses_a_wrong_extension(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"'\.xyz' is not one of \.png, \.svg, \.pdf"):
        check_output(tmp_path / "f.xyz", what="--plot", suffixes=(".png", ".svg", ".pdf"))
    assert check_output(tmp_path / "f.PNG", suffixes=(".png",)).name == "f.PNG"


def _full_disk(*_: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_write_with_fallback_goes_to_the_temp_dir_on_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("pa_osc.config.outputs.atomic_write_bytes", _full_disk)
    written = write_with_fallback(tmp_path / "run.npz", b"payload")
    try:
        assert written.fell_back
        assert written.requested == tmp_path / "run.npz"
        assert "No space left" in written.error
        assert written.path.read_bytes() == b"payload"
        assert not (tmp_path / "run.npz").exists()
    finally:
        written.path.unlink()


def test_rollout_save_with_fallback_keeps_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    rollout = _rollout()
    assert not rollout.save_with_fallback(tmp_path / "ok.npz").fell_back
    monkeypatch.setattr("pa_osc.config.outputs.atomic_write_bytes", _full_disk)
    written = rollout.save_with_fallback(tmp_path / "full.npz")
    try:
        assert written.fell_back
        again = Rollout.load(written.path)
        np.testing.assert_array_equal(again.q, rollout.q)
        assert again.meta["scenario"] == "unit"
    finally:
        written.path.unlink()


def test_rollout_save_failure_is_an_output_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(config_io.os, "fsync", _full_disk)
    with pytest.raises(OutputError, match="No space left on device"):
        _rollout().save(tmp_path / "run.npz")
    assert list(tmp_path.iterdir()) == []  # no half-written file left behind


@pytest.mark.parametrize(
    ("write", "phrase"),
    [
        (lambda p: p.mkdir(), "is a folder, not a rollout file"),
        (lambda p: p.write_bytes(os.urandom(256)), "not a pa_osc rollout"),
        (lambda p: p.write_text("t,q\n0,1\n"), "not a pa_osc rollout"),
        (
            lambda p: (
                np.save(p.with_suffix(".npy"), np.zeros(3)) or p.with_suffix(".npy").rename(p)
            ),
            "not a pa_osc rollout",
        ),
        (lambda p: p.write_bytes(pickle.dumps({"a": 1})), "not a pa_osc rollout"),
        (lambda p: p.write_bytes(b"PK\x03\x04" + b"\0" * 40), "damaged"),
    ],
    ids=["folder", "random", "csv", "npy", "pickle", "truncated-zip"],
)
def test_loading_what_is_not_a_rollout_says_so(tmp_path: Path, write, phrase: str) -> None:
    path = tmp_path / "run.npz"
    write(path)
    with pytest.raises(RolloutError, match=phrase) as caught:
        Rollout.load(path)
    assert "allow_pickle" not in str(caught.value)


def test_npz_with_pickled_entry_does_not_relay_numpy_advice(tmp_path: Path) -> None:
    path = tmp_path / "run.npz"
    np.savez(path, meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(RolloutError, match="damaged or not written by pa_osc") as caught:
        Rollout.load(path)
    assert "allow_pickle" not in str(caught.value)


def test_first_nonfinite_finds_the_first_bad_row() -> None:
    assert _rollout().first_nonfinite() is None
    rollout = _rollout(steps=8, nan_from=5)
    assert rollout.first_nonfinite() == 5
    head = rollout.head(5)
    assert len(head) == 5 and head.first_nonfinite() is None
    assert head.meta == rollout.meta
