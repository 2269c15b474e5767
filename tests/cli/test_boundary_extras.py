"""Optional parts checked first: a missing extra is one line with the install command,
before any work (nothing simulated, nothing written)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pa_osc.cli import extras, main


@pytest.fixture
def without(monkeypatch: pytest.MonkeyPatch) -> set[str]:
    """Modules to pretend are not installed (as in a wheel without extras)."""
    gone: set[str] = set()
    real = extras.installed
    monkeypatch.setattr(extras, "installed", lambda module: module not in gone and real(module))
    return gone


@pytest.mark.parametrize(
    ("missing", "argv", "extra"),
    [
        ("meshcat", ["simulate", "pa2_stabilization", "--html", "{tmp}/r.html"], "viz"),
        ("meshcat", ["simulate", "pa2_stabilization", "--viz"], "viz"),
        ("meshcat", ["view", "{tmp}/run.npz", "--html", "{tmp}/r.html"], "viz"),
        ("pyarrow", ["sweep", "pa2_workspace", "--out", "{tmp}/results"], "sweep"),
        ("pandas", ["sweep", "report", "{tmp}/results", "--out", "{tmp}/map.png"], "sweep"),
    ],
)
def test_a_missing_extra_is_named_before_any_work(
    without: set[str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    missing: str,
    argv: list[str],
    extra: str,
) -> None:
    without.add(missing)
    assert main([part.format(tmp=tmp_path) for part in argv]) == 2
    err = capsys.readouterr().err
    assert f"needs {missing}, which is not installed; pip install 'pa_osc[{extra}]'" in err
    assert len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # refused before anything was written


def test_installed_tells_present_from_absent() -> None:
    assert extras.installed("numpy") and not extras.installed("pa_osc_no_such_module")
