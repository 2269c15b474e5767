"""The public surface: ``__all__`` is honest and the state handed out is read-only."""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest

import pa_osc
from pa_osc import ProjectedState, Robot, Terms, project

MODULES = ["pa_osc", "pa_osc.errors", "pa_osc.description", "pa_osc.model", "pa_osc.projection"]


@pytest.mark.parametrize("module_name", MODULES)
def test_every_name_in_all_exists(module_name: str) -> None:
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if module_name == "pa_osc":
        assert names, "pa_osc must declare __all__"
    for name in names or []:
        assert hasattr(module, name), f"{module_name}.__all__ names {name!r}, which is missing"
    assert len(set(names or [])) == len(names or [])


def test_every_exception_derives_from_the_root() -> None:
    errors = [getattr(pa_osc, name) for name in pa_osc.__all__ if name.endswith("Error")]
    assert errors
    for error in errors:
        assert issubclass(error, pa_osc.PaOscError)


@pytest.fixture(scope="module")
def state() -> ProjectedState:
    robot = Robot.uniform(4, convention="y_ccw")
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


def test_robot_exposes_read_only_matrices() -> None:
    robot = Robot.uniform(3)
    for array in (robot.B, *robot.torque_limits):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.0


def test_projected_arrays_do_not_alias_the_terms(state: ProjectedState) -> None:
    assert not np.shares_memory(state.A, state.terms.M)
    assert not np.shares_memory(state.Adot, state.terms.Mdot)
