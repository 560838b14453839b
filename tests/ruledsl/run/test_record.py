"""The recorder's columns, NaN padding of lets that belong to other phases, and its frame."""

from __future__ import annotations

import math

import numpy as np

from ruledsl.plant.interface import Input, Signal
from ruledsl.run.record import Recorder, jsonable

INPUTS = (Input("throttle", "1", 0, 1, 0.0), Input("gear", "", 0, 0, "N", choices=("F", "N")))
SIGNALS = (Signal("speed", "m/s", -9, 9, True), Signal("fuel", "kg/s", 0, 9, False))


def test_rows_columns_and_types():
    r = Recorder(INPUTS, SIGNALS, ["a"])
    r.add(0.0, "p", 1, {"throttle": 0.5, "gear": "F"}, {"speed": 1.0, "fuel": 2.0}, {"a": True})
    r.add(0.02, "p", 1, {"throttle": 1, "gear": "N"}, {"speed": 3.0, "fuel": 4.0}, {"a": 0.25})
    df = r.frame()
    assert list(df.columns) == ["t", "phase", "cycle", "throttle", "gear", "speed", "fuel", "op.a"]
    assert df["throttle"].tolist() == [0.5, 1.0] and df["gear"].tolist() == ["F", "N"]
    assert df["op.a"].tolist() == [1.0, 0.25]  # bools as 0/1
    assert df["cycle"].dtype == np.int64 and df["speed"].dtype == np.float64
    assert r.column("speed") == [1.0, 3.0] and r.column("op.a") == [1.0, 0.25]


def test_lets_of_a_later_phase_get_a_column_with_nan_before():
    r = Recorder(INPUTS, SIGNALS, [])
    u = {"throttle": 0.0, "gear": "N"}
    obs = {"speed": 0.0, "fuel": 0.0}
    r.add(0.0, "a", 1, u, obs, {"x": 1.0})
    r.add(0.1, "b", 1, u, obs, {"y": 2.0})  # phase b has another let
    r.add(0.2, "b", 1, u, obs, None)
    df = r.frame()
    assert r.lets == ["x", "y"]
    assert df["op.x"].tolist()[0] == 1.0 and all(math.isnan(v) for v in df["op.x"].tolist()[1:])
    assert math.isnan(df["op.y"].iloc[0]) and df["op.y"].iloc[1] == 2.0 and math.isnan(df["op.y"].iloc[2])


def test_missing_signal_is_nan_and_empty_frame_has_all_columns():
    r = Recorder(INPUTS, SIGNALS, ["a"])
    assert list(r.frame().columns) == ["t", "phase", "cycle", "throttle", "gear", "speed", "fuel", "op.a"]
    assert len(r.frame()) == 0
    r.add(0.0, "p", 1, {"throttle": 0.0, "gear": "N"}, {"speed": 1.0}, {})
    assert math.isnan(r.frame()["fuel"].iloc[0])


def test_jsonable():
    assert jsonable({"a": (1, float("inf")), 2: np.bool_(True)}) == {"a": [1, None], "2": True}


def test_a_partial_row_is_dropped():
    r = Recorder(INPUTS, SIGNALS, ["a"])
    u, obs = {"throttle": 0.0, "gear": "N"}, {"speed": 1.0, "fuel": 0.0}
    r.add(0.0, "p", 1, u, obs, {"a": 1.0})
    r._num.extend([0.5, 2.0])  # what a Ctrl-C between two buffer writes of add() leaves
    df = r.frame()
    assert len(df) == 1 and df["speed"].tolist() == [1.0]


def test_lets_in_any_order_per_phase_and_values_that_are_not_floats():
    r = Recorder(INPUTS, SIGNALS, ["x", "y", "z"])
    u, obs = {"throttle": 0.5, "gear": "F"}, {"speed": -0.0, "fuel": 2}
    r.add(0.0, "a", 1, u, obs, {"y": 1.0, "x": 2.0})  # the columns' order, not the phase's
    r.add(0.1, "b", 1, u, obs, {"z": 3.0})
    r.add(0.2, "a", 1, u, obs, {"y": 4.0, "x": 5.0})  # phase a's order seen again
    r.add(0.3, "a", 1, u, obs, {"x": 6.0, "y": False})  # the same lets in another order
    r.add(0.4, "c", 1, u, obs, {"w": 7.0, "x": 8.0})  # a new let: a new column, NaN before
    df = r.frame()
    assert r.lets == ["x", "y", "z", "w"]
    rows = [[None if math.isnan(v) else v for v in df[c].tolist()] for c in ("op.x", "op.y", "op.z", "op.w")]
    assert rows == [[2.0, None, 5.0, 6.0, 8.0], [1.0, None, 4.0, 0.0, None],
                    [None, 3.0, None, None, None], [None, None, None, None, 7.0]]
    assert df["fuel"].tolist() == [2.0] * 5 and math.copysign(1.0, df["speed"].iloc[0]) == -1.0
    with np.testing.assert_raises(TypeError):  # a value that is no number is refused, as array refuses it
        r.add(0.5, "a", 1, u, {"speed": "fast", "fuel": 0.0}, None)
    with np.testing.assert_raises(TypeError):
        r.add(0.5, "a", 1, u, obs, {"x": "high"})
