"""The public surface: every ``__all__`` name exists, every object is imported from the
module that defines it (no re-export shims, no old module paths), and the state handed
out is read-only."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import pa_osc
from pa_osc import ProjectedState, Robot, Terms, project


def _modules() -> list[tuple[str, bool]]:
    """(name, is a package) of every module of pa_osc but the ``python -m`` entry points."""
    found = [("pa_osc", True)]
    for info in pkgutil.walk_packages(pa_osc.__path__, "pa_osc."):
        if info.name.rsplit(".", 1)[-1] != "__main__":
            found.append((info.name, info.ispkg))
    return found


MODULES = [name for name, _ in _modules()]
PLAIN_MODULES = [name for name, package in _modules() if not package]
PACKAGES = [name for name, package in _modules() if package]

# Modules that still gather names defined in their siblings, each until its folder
# becomes a package (whose ``__init__`` then lists them): the rig config
# (config/rig.py, rig_config.py, rig_specs.py) and the Meshcat scene of the URDF replay.
FACADES = {
    "pa_osc.config.rig",
    "pa_osc.viz.meshcat_scene",
}

# Old module paths, removed (each object is imported from the module named in the
# CHANGELOG): none may come back as a re-export shim.
REMOVED = [
    "pa_osc.model",
    "pa_osc.projection",
    "pa_osc.tasks",
    "pa_osc.controllers",
    "pa_osc.qp",
    "pa_osc.description",
    "pa_osc.scenario",
    "pa_osc.paper",
    "pa_osc.bench",
    "pa_osc.hardware.config",
    "pa_osc.sweep.spec",
    "pa_osc.core.cyclic_model",
    "pa_osc.core.cyclic_projection",
    "pa_osc.core.cyclic_laws",
    "pa_osc.core.cyclic_controller",
    "pa_osc.core.point_tasks",
    "pa_osc.core.reference_laws",
    "pa_osc.core.active_set",
    "pa_osc.core.box_qp",
    "pa_osc.core.proxqp",
    "pa_osc.core.qp_polish",
    "pa_osc.core.qp_values",
    "pa_osc.config.cyclic_robot",
    "pa_osc.config.cyclic_scenario",
    "pa_osc.simulation.cyclic",
    "pa_osc.tools.cyclic_bench",
    "pa_osc.tools.identification_study",
    "pa_osc.tools.study_runs",
    "pa_osc.tools.rig_campaign",
    "pa_osc.hardware.runner",
    "pa_osc.hardware.signals",
    "pa_osc.viz.budget",
    "pa_osc.simulation.momentum",
    "pa_osc.core.qp.report",
]


def _exported(module_name: str) -> list[tuple[str, object]]:
    """The classes and functions a module lists in ``__all__``."""
    module = importlib.import_module(module_name)
    values = [(name, getattr(module, name)) for name in getattr(module, "__all__", ())]
    return [(n, v) for n, v in values if inspect.isclass(v) or inspect.isfunction(v)]


def test_the_walk_finds_every_layer() -> None:
    for layer in ("core", "config", "simulation", "hardware", "sweep", "viz", "tools", "cli"):
        assert f"pa_osc.{layer}" in PACKAGES
    assert len(PLAIN_MODULES) > 100


@pytest.mark.parametrize("module_name", MODULES)
def test_every_name_in_all_exists(module_name: str) -> None:
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if module_name == "pa_osc":
        assert names, "pa_osc must declare __all__"
    for name in names or []:
        assert hasattr(module, name), f"{module_name}.__all__ names {name!r}, which is missing"
    assert len(set(names or [])) == len(names or [])


@pytest.mark.parametrize("module_name", sorted(set(PLAIN_MODULES) - FACADES))
def test_a_module_exports_only_what_it_defines(module_name: str) -> None:
    """No module re-exports a class or function of another one: each has one home."""
    foreign = [
        f"{name} (from {value.__module__})"  # type: ignore[attr-defined]
        for name, value in _exported(module_name)
        if value.__module__ != module_name  # type: ignore[attr-defined]
    ]
    assert not foreign, f"{module_name} re-exports {', '.join(foreign)}: import them from there"


@pytest.mark.parametrize("module_name", sorted(FACADES))
def test_the_remaining_facades_still_gather_names(module_name: str) -> None:
    """Each entry of FACADES is still one: delete it there once its module is cleaned."""
    assert any(
        value.__module__ != module_name  # type: ignore[attr-defined]
        for _, value in _exported(module_name)
    ), f"{module_name} defines all it exports now: remove it from FACADES"


@pytest.mark.parametrize("package", PACKAGES)
def test_a_package_hands_out_the_objects_of_their_home_module(package: str) -> None:
    """What ``pa_osc``, ``pa_osc.core``, ... list is the very object of the module that
    defines it: the package itself or a plain module, not another package or a shim."""
    for name, value in _exported(package):
        home = value.__module__  # type: ignore[attr-defined]
        if not home.startswith("pa_osc."):
            continue
        assert home == package or home in PLAIN_MODULES, f"{package}.{name} is from {home}"
        assert getattr(importlib.import_module(home), value.__name__) is value, (package, name)  # type: ignore[attr-defined]


@pytest.mark.parametrize("old", REMOVED)
def test_old_module_paths_are_gone(old: str) -> None:
    path = Path(pa_osc.__file__).parent.joinpath(*old.split(".")[1:])
    assert not path.with_suffix(".py").exists(), f"{old} is back: import from the real module"
    assert not path.is_dir(), f"{old} is back as a package"


def test_every_exception_derives_from_the_root() -> None:
    errors = [getattr(pa_osc, name) for name in pa_osc.__all__ if name.endswith("Error")]
    assert errors
    for error in errors:
        assert issubclass(error, pa_osc.PaOscError)


@pytest.fixture(scope="module")
def state(uniform_robot: Callable[..., Robot]) -> ProjectedState:
    robot = uniform_robot(4, convention="y_ccw")
    return project(robot.terms(np.array([0.1, 0.5, -0.4, 0.9]), np.array([0.3, -0.2, 0.5, 0.1])))


def array_fields(value: object) -> dict[str, np.ndarray]:
    arrays = {
        field.name: getattr(value, field.name)
        for field in dataclasses.fields(value)  # type: ignore[arg-type]
        if isinstance(getattr(value, field.name), np.ndarray)
    }
    assert arrays
    return arrays


@pytest.mark.parametrize("which", ["terms", "projected"])
def test_arrays_are_read_only(state: ProjectedState, which: str) -> None:
    value = state.terms if which == "terms" else state
    for name, array in array_fields(value).items():
        assert not array.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            array[(0,) * array.ndim] = 1.0
        with pytest.raises(ValueError, match="read-only"):
            array += 1.0


def test_value_objects_are_frozen(state: ProjectedState) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.P = np.eye(4)  # type: ignore[misc]
    terms: Terms = state.terms
    with pytest.raises(dataclasses.FrozenInstanceError):
        terms.M = np.eye(4)  # type: ignore[misc]


def test_robot_exposes_read_only_matrices(uniform_robot: Callable[..., Robot]) -> None:
    robot = uniform_robot(3)
    for array in (robot.B, *robot.torque_limits):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.0


def test_projected_arrays_do_not_alias_the_terms(state: ProjectedState) -> None:
    assert not np.shares_memory(state.A, state.terms.M)
    assert not np.shares_memory(state.Adot, state.terms.Mdot)


@pytest.mark.parametrize("module", ["pa_osc", "pa_osc.cli"])
def test_python_m_runs_the_command(module: str) -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: pa-osc")
