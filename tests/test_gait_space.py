"""Gait spaces: validation names the parameter, the value and the bounds; vectors round-trip; clip clips."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import BIPED, CPG, GAIT_SPACES, LOCUS, GaitSpace, Parameter, ProtocolError, gait_space

in_bounds = st.tuples(*(st.floats(p.low, p.high) for p in LOCUS.parameters))


def test_locus_space() -> None:
    assert gait_space("locus") is LOCUS and GAIT_SPACES == {"locus": LOCUS, "cpg": CPG, "biped": BIPED}
    assert len(LOCUS) == 12 == len(set(LOCUS.names))
    assert LOCUS.validate(LOCUS.defaults) == LOCUS.defaults
    assert np.all(LOCUS.lows < LOCUS.highs)
    assert LOCUS.parameter("period_s").unit == "s"


def test_unknown_kind_and_parameter() -> None:
    with pytest.raises(ProtocolError, match="unknown gait kind 'trot'; known: locus, cpg, biped"):
        gait_space("trot")
    with pytest.raises(ProtocolError, match="unknown locus gait parameter 'speed'; known: period_s, "):
        LOCUS.parameter("speed")


def test_bad_default_is_a_programming_error() -> None:
    with pytest.raises(ValueError, match=r"x: default 2 outside \[0, 1\]"):
        Parameter("x", "m", 0, 1, 2, "")


def with_value(name: str, value: object) -> dict[str, object]:
    return {**LOCUS.defaults, name: value}


def bounds(name: str) -> str:
    """The bounds of a parameter as its error message shows them, so retuned bounds keep the tests valid."""
    p = LOCUS.parameter(name)
    return re.escape(f"[{p.low}, {p.high}] {p.unit}")


def test_missing_and_unknown_parameters() -> None:
    p = LOCUS.parameter("stride_m")
    params = {k: v for k, v in LOCUS.defaults.items() if k != "stride_m"}
    with pytest.raises(
        ProtocolError, match=re.escape(f"missing locus gait parameter 'stride_m' (m, allowed [{p.low}, ")
    ):
        LOCUS.validate(params)
    with pytest.raises(ProtocolError, match="unknown locus gait parameter 'speed'; known: period_s"):
        LOCUS.validate(with_value("speed", 1.0))
    with pytest.raises(ProtocolError, match="locus gait parameters must be a mapping, got list"):
        LOCUS.validate([1.0, 2.0])  # type: ignore[arg-type]


@pytest.mark.parametrize("value", ["fast", True, None, [1.0]])
def test_non_numbers_are_refused(value: object) -> None:
    with pytest.raises(
        ProtocolError,
        match=f"period_s must be a number in {bounds('period_s')}, got {re.escape(repr(value))}",
    ):
        LOCUS.validate(with_value("period_s", value))


@pytest.mark.parametrize(
    ("name", "value", "shown"),
    [
        ("duty_factor", math.nan, "nan"),
        ("stride_m", math.inf, "inf"),
        ("front_x_m", 0.2, "0.2"),
        ("rear_height_m", 0, "0.0"),
        ("period_s", -1, "-1.0"),
    ],
)
def test_non_finite_and_out_of_bounds_values_are_refused(name: str, value: float, shown: str) -> None:
    with pytest.raises(ProtocolError, match=f"{name} must be in {bounds(name)}, got {shown}$"):
        LOCUS.validate(with_value(name, value))


def test_validate_returns_floats_in_space_order() -> None:
    shuffled = dict(reversed(list(with_value("period_s", 1).items())))
    out = LOCUS.validate(shuffled)
    assert list(out) == list(LOCUS.names) and out["period_s"] == 1.0 and type(out["period_s"]) is float


@given(in_bounds)
def test_vector_round_trip(values: tuple[float, ...]) -> None:
    params = LOCUS.from_vector(np.array(values))
    assert list(params) == list(LOCUS.names)
    np.testing.assert_array_equal(LOCUS.to_vector(params), values)


def test_from_vector_refuses_wrong_shape_and_out_of_bounds() -> None:
    with pytest.raises(ProtocolError, match=r"locus gait vector must have 12 entries, got shape \(11,\)"):
        LOCUS.from_vector(np.zeros(11))
    with pytest.raises(ProtocolError, match=f"period_s must be in {bounds('period_s')}, got -0.75"):
        LOCUS.from_vector(LOCUS.lows - 1)
    vector = LOCUS.to_vector(LOCUS.defaults)
    vector[3] = math.nan
    with pytest.raises(ProtocolError, match=f"rear_lift_m must be in {bounds('rear_lift_m')}, got nan"):
        LOCUS.from_vector(vector)


@given(st.lists(st.floats(-1e3, 1e3), min_size=12, max_size=12))
def test_clip_lands_in_bounds_and_keeps_inside_values(values: list[float]) -> None:
    clipped = LOCUS.clip(np.array(values))
    assert np.all(LOCUS.lows <= clipped) and np.all(clipped <= LOCUS.highs)
    inside = (LOCUS.lows <= values) & (np.array(values) <= LOCUS.highs)
    np.testing.assert_array_equal(clipped[inside], np.array(values)[inside])
    LOCUS.from_vector(clipped)


def test_a_space_is_immutable_data() -> None:
    space = GaitSpace("toy", (Parameter("a_m", "m", 0.0, 1.0, 0.5, "a"),))
    assert space.defaults == {"a_m": 0.5} and space.names == ("a_m",)
    with pytest.raises(AttributeError):
        space.kind = "other"  # type: ignore[misc]
