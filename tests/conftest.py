"""Shared fixtures: an isolated URDF cache and the repository root."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Point ``PA_OSC_CACHE`` at a per-session temporary directory.

    Generated URDFs are cached there instead of in ``~/.cache``; subprocesses
    started by the tests inherit the variable.
    """
    cache = tmp_path_factory.mktemp("pa_osc_cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PA_OSC_CACHE", str(cache))
        yield cache


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The root of the source checkout (where ``configs/`` and ``urdf/`` live)."""
    return REPO_ROOT
