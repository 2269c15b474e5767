"""The public surface: ``__all__`` is honest, old module paths still work, and the state
handed out is read-only."""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable

import numpy as np
import pytest

import pa_osc
from pa_osc import ProjectedState, Robot, Terms, project

# every public module of the layers (docs/architecture.md) ...
MODULES = [
    "pa_osc",
    "pa_osc.errors",
    "pa_osc.core",
    "pa_osc.core.model",
    "pa_osc.core.projection",
    "pa_osc.core.tasks",
    "pa_osc.core.laws",
    "pa_osc.core.qp",
    "pa_osc.core.controller",
    "pa_osc.core.cyclic_checks",
    "pa_osc.config.io",
    "pa_osc.config.robot",
    "pa_osc.config.robot_params",
    "pa_osc.config.friction",
    "pa_osc.config.urdf",
    "pa_osc.config.scenario",
    "pa_osc.config.scenario_checks",
    "pa_osc.config.rig",
    "pa_osc.config.sweep",
    "pa_osc.config.reference",
    "pa_osc.simulation",
    "pa_osc.identification",
    "pa_osc.tools.cyclic_bench",
    "pa_osc.viz",
    "pa_osc.viz.mesh_visuals",
    "pa_osc.viz.model_scene",
    "pa_osc.viz.model_replay",
    "pa_osc.hardware",
    "pa_osc.sweep",
    "pa_osc.tools.bench",
    "pa_osc.tools.paper",
    "pa_osc.tools.identification_study",
    "pa_osc.tools.study_runs",
    "pa_osc.cli",
]
# ... and the old paths, kept as re-exports of the objects' new homes
SHIMS = [
    "pa_osc.model",
    "pa_osc.projection",
    "pa_osc.tasks",
    "pa_osc.controllers",
    "pa_osc.qp",
    "pa_osc.description",
    "pa_osc.scenario",
    "pa_osc.hardware.config",
    "pa_osc.sweep.spec",
    "pa_osc.bench",
    "pa_osc.paper",
]


@pytest.mark.parametrize("module_name", MODULES + SHIMS)
def test_every_name_in_all_exists(module_name: str) -> None:
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if module_name == "pa_osc":
        assert names, "pa_osc must declare __all__"
    for name in names or []:
        assert hasattr(module, name), f"{module_name}.__all__ names {name!r}, which is missing"
    assert len(set(names or [])) == len(names or [])


@pytest.mark.parametrize("old", SHIMS)
def test_old_module_paths_re_export_the_objects_of_the_new_ones(old: str) -> None:
    """An old path hands out the very objects of their new home, not copies or wrappers."""
    module = importlib.import_module(old)
    names = list(getattr(module, "__all__", ()))
    assert names, f"{old} re-exports nothing"
    moved = 0
    for name in names:
        value = getattr(module, name)
        home = getattr(value, "__module__", None)
        if not (isinstance(value, type) or callable(value)) or home is None:
            continue  # a constant: its existence is checked above
        assert home != old, f"{old}.{name} is defined in the shim, not re-exported"
        assert getattr(importlib.import_module(home), value.__name__) is value, (old, name)
        moved += 1
    assert moved, f"{old} re-exports no class or function"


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
