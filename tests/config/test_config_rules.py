"""One rule set for every schema: each rule refused with a ConfigError that names the key.

The coercion layer (:mod:`pa_osc.config.coerce`), the shared ranges
(:mod:`pa_osc.config.rules`), and one table of bad values per schema (robot, scenario,
rig, sweep), each checked through the YAML loader and, where it exists, through the
value object's constructor: both paths obey the same rule.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pa_osc import ConfigError
from pa_osc.config import coerce, io, rules
from pa_osc.config.coerce import FieldError, Range
from pa_osc.config.expression import expressions, parse_expression
from tests.support.config_rules import refused


# ------------------------------------------------------------------ coerce.number
@pytest.mark.parametrize(
    ("value", "rule", "fragment"),
    [
        (True, coerce.ANY, "a boolean is not a number"),
        (False, coerce.ANY, "a boolean is not a number"),
        (np.bool_(True), coerce.ANY, "a boolean is not a number"),
        ("1.0", coerce.ANY, "a string is not a number"),
        (None, coerce.ANY, "expected a number, got None"),
        ([1.0], coerce.ANY, "expected a number"),
        (math.nan, coerce.ANY, "must be a finite number"),
        (math.inf, coerce.ANY, "must be a finite number"),
        (0.0, Range(0.0, low_open=True), "must be a finite number > 0, got 0.0"),
        (-1e-9, Range(0.0), "must be a finite number ≥ 0"),
        (2.0, Range(high=2.0, high_open=True), "must be a finite number < 2"),
        (2.5, Range(0.0, 2.0), "≥ 0 and ≤ 2"),
        (5.0, Range(0.0, 1.0, unit="m"), "≤ 1 [m], got 5.0"),
    ],
)
def test_number_refuses(value: Any, rule: Range, fragment: str) -> None:
    message = refused(lambda: coerce.number(value, "key.path", rule), "key.path: ", fragment)
    assert "; " in message  # the fix follows the problem


@pytest.mark.parametrize(
    ("value", "rule"),
    [
        (0, Range(0.0)),
        (2.0, Range(0.0, 2.0)),
        (np.float64(0.5), Range(0.0, 1.0, low_open=True, high_open=True)),
        (np.int64(3), coerce.ANY),
        (-1e300, coerce.ANY),
    ],
)
def test_number_accepts(value: Any, rule: Range) -> None:
    result = coerce.number(value, "x", rule)
    assert type(result) is float and result == float(value)


def test_range_text_names_both_bounds_and_the_unit() -> None:
    assert rules.MASS.describe() == "> 0 and ≤ 1e+06 [kg]"
    assert Range(0.0, 1.0, high_open=True).describe() == "≥ 0 and < 1"
    assert coerce.ANY.describe() == ""


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        (True, "a boolean is not a number"),
        (2.0, "expected a whole number, got 2.0"),
        ("3", "a string is not a number"),
        (0, "must lie in 1..10, got 0"),
        (11, "must lie in 1..10, got 11"),
    ],
)
def test_integer_refuses(value: Any, fragment: str) -> None:
    refused(lambda: coerce.integer(value, "count", 1, 10), "count: ", fragment)


def test_integer_with_one_bound_says_so() -> None:
    refused(lambda: coerce.integer(-1, "seed", 0), "seed: must be ≥ 0, got -1")
    assert coerce.integer(np.int32(4), "seed", 0) == 4


def test_one_of_compares_type_and_value() -> None:
    assert coerce.one_of(-1, (1, -1), "direction") == -1
    refused(lambda: coerce.one_of(True, (1, -1), "direction"), "True is not one of 1, -1")
    refused(lambda: coerce.one_of(1.0, (1, -1), "direction"), "1.0 is not one of 1, -1")
    refused(lambda: coerce.one_of("lqr", ("pd", "id"), "law"), "law: 'lqr' is not one of pd, id")


def test_flag_and_text() -> None:
    assert coerce.flag(False, "warm_start") is False
    refused(lambda: coerce.flag(1, "warm_start"), "warm_start: expected true or false")
    refused(lambda: coerce.text(5, "name"), "name: expected a non-empty text, got 5")
    refused(lambda: coerce.text("", "name", empty=False), "name:")


def test_vector_fixed_and_any_length() -> None:
    assert coerce.vector([1, 2.5], "v", length=2) == (1.0, 2.5)
    assert coerce.vector(np.array([1.0, 2.0, 3.0]), "v") == (1.0, 2.0, 3.0)
    refused(lambda: coerce.vector([1, 2, 3], "v", length=2), "v: expected 2 numbers, got 3")
    refused(lambda: coerce.vector(1.0, "v"), "v: expected a list of numbers")
    refused(lambda: coerce.vector(np.eye(2), "v"), "v: expected a list")
    refused(
        lambda: coerce.vector([1.0, -2.0], "v", Range(0.0)), "v[1]: must be a finite number ≥ 0"
    )
    refused(lambda: coerce.vector([1.0, True], "v"), "v[1]: ", "a boolean is not a number")


def test_per_joint_is_one_number_or_one_per_joint() -> None:
    assert coerce.per_joint(2, 3, "u") == (2.0, 2.0, 2.0)
    assert coerce.per_joint([1, 2], 2, "u") == (1.0, 2.0)
    refused(lambda: coerce.per_joint([1, 2, 3], 2, "u"), "give one number or exactly 2", "got 3")
    refused(
        lambda: coerce.per_joint([1, -2], 2, "u", Range(0.0, low_open=True), first_joint=2),
        "u[1] (joint 3): must be a finite number > 0",
    )


def test_check_keys_names_the_unknown_and_the_missing_keys() -> None:
    data = {"a": 1, "z": 2}
    refused(
        lambda: coerce.check_keys(data, required=("a",), optional=("b",), where="f: s"),
        "f: s: unknown key 'z'; allowed keys are a, b",
    )
    refused(
        lambda: coerce.check_keys({}, required=("a",), where="f"), "f: missing required key 'a'"
    )
    refused(lambda: coerce.mapping([1], "f: s", required=("a",)), "f: s: expected a mapping")


def test_parse_expression_reads_numbers_and_arithmetic_in_pi() -> None:
    assert parse_expression("2*pi/4") == pytest.approx(math.pi / 2)
    assert parse_expression("1e-3") == 1e-3  # a tolerance, not an angle
    refused(lambda: parse_expression("1e400", where="dt"), "dt: ", "not finite")
    refused(lambda: parse_expression("lots", where="gains.kp"), "gains.kp: ", "'lots'")


def test_expressions_keep_the_nesting() -> None:
    assert expressions([["pi", 0], [0, "2"]], "k") == [[math.pi, 0.0], [0.0, 2.0]]
    assert expressions([[1], [2, 3]], "k") == [[1.0], [2.0, 3.0]]  # ragged stays ragged
    refused(lambda: expressions([1, ["x"]], "k"), "k[1][0]: ")


def test_located_puts_file_and_parent_in_front_once() -> None:
    def inner() -> None:
        with coerce.located("link"):
            raise FieldError("mass", "must be > 0")

    with pytest.raises(FieldError) as info, coerce.located("robot.yaml", "links[2]"):
        inner()
    assert str(info.value) == "robot.yaml: links[2].mass: must be > 0"
    assert info.value.path == "links[2].mass" and info.value.source == "robot.yaml"
    with pytest.raises(ConfigError) as plain, coerce.located("f.yaml", "qp"):
        raise ConfigError("qp weight r must be > 0")
    assert str(plain.value) == "f.yaml: qp: qp weight r must be > 0"


def test_yaml_reads_exponent_numbers_as_numbers_and_quoted_ones_as_text(tmp_path: Path) -> None:
    path = tmp_path / "n.yaml"
    path.write_text('a: 1e-3\nb: 1e300\nc: "1.0"\nd: 2\ne: -1.5E+2\nf: pi/2\n')
    assert io.load_yaml_mapping(path) == {
        "a": 1e-3,
        "b": 1e300,
        "c": "1.0",
        "d": 2,
        "e": -150.0,
        "f": "pi/2",
    }


# ------------------------------------------------------------------ shared rules
def test_gain_shapes_and_bounds() -> None:
    assert rules.gain(5, "kp").shape == ()
    assert rules.gain([1, 2], "kp").tolist() == [1.0, 2.0]
    assert rules.gain(np.eye(2), "kp").shape == (2, 2)
    refused(lambda: rules.gain("lots", "gains.kp"), "gains.kp: expected a number")
    refused(lambda: rules.gain([[1, 2], [3]], "gains.kp"), "gains.kp: ", "2×2 matrix")
    refused(lambda: rules.gain([1, [2, 3]], "gains.kp"), "2×2 matrix")
    refused(lambda: rules.gain([1, 2, 3], "gains.kp"), "2×2 matrix")
    refused(lambda: rules.gain(-1, "kp"), "kp: must be a finite number ≥ 0")
    refused(lambda: rules.gain(1e300, "kp"), "kp: must be a finite number ≥ 0 and ≤ 1e+06")
    refused(lambda: rules.gain([[1, 0], [0, True]], "kp"), "kp[1][1]: ", "boolean")
    refused(lambda: rules.check_gain([[1, 0], [0, -1]], "gains.kd"), "gains.kd: ", "semi-definite")
