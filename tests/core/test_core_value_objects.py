"""The core's value objects are plain: frozen dataclasses or NamedTuples, no attribute tricks."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest

import pa_osc.core as core
from pa_osc import Robot, project
from pa_osc.core.controller import ControlStep
from pa_osc.core.model import Terms
from pa_osc.core.projection import ProjectedState
from pa_osc.core.qp import QPResult, SolveReport, TorqueQPProblem
from pa_osc.core.step_work import StepArrays, StepDiagnostics
from pa_osc.core.tasks import Reference

DATACLASSES = (Terms, ProjectedState, QPResult, ControlStep)
NAMED_TUPLES = (Reference, StepArrays, StepDiagnostics, TorqueQPProblem, SolveReport)


@pytest.mark.parametrize("cls", DATACLASSES)
def test_value_objects_are_frozen_dataclasses_without_attribute_hooks(cls: type) -> None:
    assert dataclasses.is_dataclass(cls)
    assert cls.__dataclass_params__.frozen  # type: ignore[attr-defined]
    for hook in ("__getattr__", "__new__", "__setattr__"):
        assert hook not in vars(cls) or hook == "__setattr__", (cls, hook)


@pytest.mark.parametrize("cls", NAMED_TUPLES)
def test_hot_records_are_named_tuples(cls: type) -> None:
    assert issubclass(cls, tuple) and hasattr(cls, "_fields")
    assert "__getattr__" not in vars(cls)


def test_no_core_module_bypasses_the_dataclass_machinery() -> None:
    # no __getattr__ / __new__ / __dict__.update anywhere in pa_osc/core
    from pathlib import Path

    for path in Path(core.__file__).parent.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for trick in ("def __getattr__", "__new__(", "__dict__.update", "__dict__["):
            assert trick not in text, f"{path.name}: {trick}"


def test_deferred_fields_read_the_same_before_and_after_a_copy() -> None:
    robot = Robot.uniform(5, convention="standard")
    rng = np.random.default_rng(5)
    q, dq = rng.uniform(-np.pi, np.pi, 5), rng.uniform(-1, 1, 5)
    reference = project(robot.terms(q, dq))
    touched = project(robot.terms(q, dq))
    _ = (touched.Mbar, touched.terms.Minv)  # some deferred fields computed before the copy
    for state in (copy.deepcopy(touched), pickle.loads(pickle.dumps(project(robot.terms(q, dq))))):
        for name in ("P", "J", "A", "Adot", "A_pinv", "Pdot", "Mbar", "cbar", "Jdot"):
            value = getattr(state, name)
            np.testing.assert_array_equal(value, getattr(reference, name))
            assert not value.flags.writeable, name
        assert state.p1 == reference.p1
        for name in ("h", "Mdot", "Minv"):
            value = getattr(state.terms, name)
            np.testing.assert_array_equal(value, getattr(reference.terms, name))
            assert not value.flags.writeable, name
    with pytest.raises(dataclasses.FrozenInstanceError):
        reference.terms = reference.terms  # type: ignore[misc]
