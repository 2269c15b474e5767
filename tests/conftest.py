"""Shared fixtures: an isolated URDF cache, the repository's paths, the reference robots,
scenarios and the rig config.

The objects are built once per session and shared between tests: treat them as
read-only (a test that needs a variant makes one with ``dataclasses.replace``,
``Scenario.with_overrides`` or its own constructor call, never by changing the shared one).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from hypothesis import HealthCheck, settings

from pa_osc import Robot, Scenario

if TYPE_CHECKING:
    from pa_osc.config.rig import RigConfig

REPO_ROOT = Path(__file__).resolve().parent.parent

# hypothesis profiles (tests/core/test_properties.py): "ci" by default, "long" on demand with
# `pytest --hypothesis-profile=long`; both derandomized, so every run draws the same cases
_HYPOTHESIS = {
    "derandomize": True,
    "database": None,
    "deadline": None,
    "print_blob": True,
    "suppress_health_check": (HealthCheck.too_slow, HealthCheck.filter_too_much),
}
settings.register_profile("ci", max_examples=10, **_HYPOTHESIS)
settings.register_profile("long", max_examples=200, **_HYPOTHESIS)


def pytest_configure(config: pytest.Config) -> None:
    """Load the "ci" hypothesis profile unless ``--hypothesis-profile`` names another."""
    if not config.getoption("hypothesis_profile", default=None):
        settings.load_profile("ci")


# the import names of the optional extras' packages: (the package, the extra that brings it)
EXTRAS = {
    "meshcat": ("meshcat", "viz"),
    "trimesh": ("trimesh", "viz"),
    "can": ("python-can", "rig"),
    "dask": ("dask", "sweep"),
    "distributed": ("distributed", "sweep"),
    "pandas": ("pandas", "sweep"),
    "pyarrow": ("pyarrow", "sweep"),
    "yourdfpy": ("yourdfpy", "urdf"),
}


def pytest_runtest_setup(item: pytest.Item) -> None:
    """Skip a test marked ``@pytest.mark.needs("pandas", ...)`` unless those import."""
    for mark in item.iter_markers("needs"):
        for module in mark.args:
            package, extra = EXTRAS[module]
            pytest.importorskip(module, reason=f"needs {package}: pip install 'pa_osc[{extra}]'")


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


@pytest.fixture(scope="session")
def configs_dir(repo_root: Path) -> Path:
    """The reference configs: ``configs/{robots,scenarios,rigs,sweeps}/*.yaml``."""
    return repo_root / "configs"


@pytest.fixture(scope="session")
def scenario_path(configs_dir: Path) -> Callable[[str], Path]:
    """``scenario_path("pa2_stabilization")``: the shipped scenario file of that name."""

    def path(name: str) -> Path:
        found = configs_dir / "scenarios" / f"{name}.yaml"
        assert found.is_file(), f"no shipped scenario {name!r}"
        return found

    return path


@pytest.fixture(scope="session")
def reference_robot(configs_dir: Path) -> Callable[[str], Robot]:
    """``reference_robot("pa2")``: the shipped robot config of that name, built once."""

    @functools.cache
    def robot(name: str) -> Robot:
        return Robot.from_config(configs_dir / "robots" / f"{name}.yaml")

    return robot


@pytest.fixture(scope="session")
def uniform_robot() -> Callable[..., Robot]:
    """``uniform_robot(n, convention="standard")``: N uniform links, built once each."""

    @functools.cache
    def robot(n: int, convention: str = "standard") -> Robot:
        return Robot.uniform(n, convention=convention)

    return robot


@pytest.fixture(scope="session")
def reference_scenario(scenario_path: Callable[[str], Path]) -> Callable[[str], Scenario]:
    """``reference_scenario("pa2_tracking")``: the shipped scenario, loaded once."""

    @functools.cache
    def scenario(name: str) -> Scenario:
        return Scenario.from_yaml(scenario_path(name))

    return scenario


@pytest.fixture(scope="session")
def rig_path(configs_dir: Path) -> Path:
    """The reference rig config, ``configs/rigs/pa2_rig.yaml``."""
    return configs_dir / "rigs" / "pa2_rig.yaml"


@pytest.fixture(scope="session")
def rig_config(rig_path: Path) -> RigConfig:
    """The reference rig config, loaded once."""
    from pa_osc.config.rig import load_rig

    return load_rig(rig_path)
