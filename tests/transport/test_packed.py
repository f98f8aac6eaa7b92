"""The fixed binary layouts: a message comes back as it was sent, its bytes are the documented ones, and
every malformed payload is refused with the field named."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from hw.franka.messages import ArmReport, Setpoint
from transport.codec import CodecError
from transport.packed import Layout

LAYOUT = Layout("test.kind", [("n", "i8"), ("x", "f8"), ("v", "f8[3]"), ("age", "f8?"), ("ok", "bool"),
                              ("name", "str"), ("tags", "str[]")])
VALUES = {"n": -3, "x": 1.5, "v": np.array([1.0, 2.0, 3.0]), "age": None, "ok": True, "name": "left",
          "tags": ("a", "bé")}


def test_a_message_round_trips_with_every_field_type():
    out = LAYOUT.decode(LAYOUT.encode(VALUES))
    assert out.keys() == VALUES.keys()
    assert out["n"] == -3 and out["x"] == 1.5 and out["age"] is None and out["ok"] is True
    assert out["name"] == "left" and out["tags"] == ("a", "bé")
    assert out["v"].dtype == np.float64 and np.array_equal(out["v"], VALUES["v"])
    assert LAYOUT.decode(LAYOUT.encode({**VALUES, "age": 0.25}))["age"] == 0.25


def test_the_bytes_are_the_documented_layout():
    data = LAYOUT.encode({**VALUES, "age": 0.25, "tags": ("a",)})
    kind = b"test.kind"
    numbers = struct.pack("<qd3d?d?", -3, 1.5, 1.0, 2.0, 3.0, True, 0.25, True)
    strings = struct.pack("<H", 4) + b"left" + struct.pack("<HH", 1, 1) + b"a"
    assert data == b"BIAF" + struct.pack("<HH", 1, len(kind)) + kind + numbers + strings


@pytest.mark.parametrize("field, value, problem", [
    ("x", float("nan"), "not finite"), ("x", "1", "must be a number"), ("n", 1.5, "must be an integer"),
    ("v", [1.0, 2.0], "shape"), ("v", [1.0, np.inf, 0.0], "non-finite"), ("name", 3, "must be a string"),
])
def test_encoding_a_bad_value_names_its_field(field, value, problem):
    with pytest.raises(CodecError, match=problem) as error:
        LAYOUT.encode({**VALUES, field: value})
    assert error.value.field == field


def test_encoding_without_a_field_names_it():
    with pytest.raises(CodecError, match="missing") as error:
        LAYOUT.encode({k: v for k, v in VALUES.items() if k != "ok"})
    assert error.value.field == "ok"


def test_a_nonfinite_number_on_the_wire_is_refused():
    good = LAYOUT.encode(VALUES)
    head = 4 + 4 + len(b"test.kind")
    bad = good[:head + 8] + struct.pack("<d", float("nan")) + good[head + 16:]
    with pytest.raises(CodecError, match="not finite") as error:
        LAYOUT.decode(bad)
    assert error.value.field == "x"


@pytest.mark.parametrize("cut, field, problem", [
    (3, "payload", "shorter than the 8-byte preamble"), (20, "payload", "shorter than a 'test.kind' message"),
    (-1, "tags[1]", "run past the end"), (-4, "tags[1]", "ends before its length"),
])
def test_a_truncated_payload_names_where_it_ends(cut, field, problem):
    with pytest.raises(CodecError, match=problem) as error:
        LAYOUT.decode(LAYOUT.encode(VALUES)[:cut])
    assert error.value.field == field


def test_the_wrong_magic_version_kind_or_trailing_bytes_are_refused():
    good = LAYOUT.encode(VALUES)
    cases = [(b"BIAS" + good[4:], "payload", "not a packed"),
             (good[:4] + b"\x02\x00" + good[6:], "version", "version 2"),
             (Layout("test.other", LAYOUT.fields).encode(VALUES), "kind", "got 'test.other'"),
             (good + b"\0", "payload", "1 bytes follow")]
    for data, field, problem in cases:
        with pytest.raises(CodecError, match=problem) as error:
            LAYOUT.decode(data)
        assert error.value.field == field


def test_a_layout_puts_its_numbers_before_its_strings():
    with pytest.raises(ValueError, match="before the string fields"):
        Layout("bad", [("name", "str"), ("x", "f8")])
    with pytest.raises(ValueError, match="unknown type"):
        Layout("bad", [("x", "f4")])


def test_the_bridges_messages_round_trip():
    sp = Setpoint("run-1", 7, np.linspace(0, 1, 7), np.full(7, 0.1), 12.5, 0.05)
    back = Setpoint.decode(sp.encode())
    assert (back.session, back.seq, back.stamp, back.ttl_s) == ("run-1", 7, 12.5, 0.05)
    assert np.array_equal(back.q, sp.q) and np.array_equal(back.dq, sp.dq)
    report = ArmReport("left", 3, 1.25, np.zeros(7), np.ones(7), np.full(7, 2.0), 0.04, -0.01, 6, 0.002, True,
                       ("joint_limit", "reflex"), "q[2] beyond its limit", "Move")
    back = ArmReport.decode(report.encode())
    assert back.faults == report.faults and back.command_age_s == 0.002 and back.stale is True
    assert np.array_equal(back.tau_ext, report.tau_ext) and back.mode == "Move"
    with pytest.raises(CodecError, match="non-empty") as error:
        Setpoint.decode(Setpoint("", 0, sp.q, sp.dq, 0.0, 0.05).encode())
    assert error.value.field == "session"
